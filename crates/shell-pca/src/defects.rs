//! Local defects of a shape set that ruin a Shell model: a triangle that
//! collapses in some shapes, or a hinge folded back onto itself in some
//! shapes but not in the others.
//!
//! **Why they matter.** The membrane energy of a tiny reference triangle
//! grows like `|T|²/|T̄|` when it is stretched back to its usual size, so one
//! input in which a triangle nearly collapsed pulls that triangle of the
//! elastic mean towards zero area; the mean's Hessian `∂₂²W[X̂,X̂]` is then
//! dominated by that triangle and its hinges, the first Shell mode is the
//! defect (a displacement of a few vertices, with a huge eigenvalue), and
//! shooting along it fails at once because a displacement of 1 % of σ
//! already flips the tiny triangle. A hinge folded back (dihedral angle
//! near ±π) in a few shapes does the same through the bending term.
//! Measured on the shared data: `goast-cactus` (cactus8: a face at 7.6e-6
//! of its usual area; cactus17: one at 7.0e-4) gave a first Shell
//! eigenvalue 75× the second and no shot frame; without those two shapes
//! (or with them repaired) mode 1 is the articulation and shooting it to 2σ
//! takes 3 Newton iterations per step.
//!
//! **Criteria** (both scale-free, compared per element with the median over
//! the *other* shapes, `median_{j≠i}`, written `median_j` below):
//! - *collapsed face*: in shape `i`, `a_i(f) < area_ratio · median_j a_j(f)`
//!   where `a_i(f) = |T_f| / Σ_g |T_g|` is the face's share of the shape's
//!   surface area;
//! - *folded hinge*: in shape `i`, either `|θ_i(e)| > fold_angle` and
//!   `|θ_i(e) − median_j θ_j(e)| > π/2`, or the hinge is folded beyond a
//!   right angle the other way round than its median (`θ_i` and the median
//!   of opposite signs, both beyond `±π/2`: between the two the flap turns
//!   through the flat fold at `±π`, where the signed angle jumps by `2π`)
//!   (θ the signed dihedral angle of
//!   [`shell_energy::geometry::hinge_dihedral_angles`], 0 for a flat hinge,
//!   radians), so a sharp crease present in every shape is not a defect.
//!   The second case was found on FAUST (session 5): two hinges at
//!   vertices 3283–3311 are creased to 137°–162° in four registrations and
//!   the other way round in the fifth; the bending term `(θ̄ − θ)²` then saw
//!   a 4.8 rad difference (unreduced; since session 7 the difference is
//!   reduced to `(−π, π]`, 1.5 rad, and the flap turns through the flat fold
//!   at no wall), the elastic mean unfolded the crease to 1°, and mode 1 was
//!   that crease snapping back, so shooting it failed at once.
//!
//! The median leaves shape `i` out so that pairs work (the geodesic and
//! shooting commands check two shapes): the median of two values is their
//! midpoint, never more than half their difference from either, so a hinge
//! creased to 163° in one FAUST pose and flat in the other (`tr_reg_000` →
//! `tr_reg_003`, hinge 16518) was not flagged, and the geodesic between
//! them had to pass that crease through the flat fold. For larger sets the
//! two medians differ little, and the one without the outlier is the better
//! reference.

use nalgebra::Vector3;
use shell_energy::Topology;
use shell_energy::geometry::{face_areas, hinge_dihedral_angles};

/// Thresholds of [`find_defects`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DefectOptions {
    /// A face is collapsed in a shape when its share of the surface area is
    /// below this fraction of its median share over the other shapes.
    pub area_ratio: f64,
    /// A hinge is folded in a shape when its dihedral angle exceeds this
    /// (radians) in absolute value and is more than π/2 from its median
    /// (or, whatever this is, when it is folded beyond a right angle the
    /// other way round than its median; see the module docs).
    pub fold_angle: f64,
    /// How [`repair_defects`] and [`repair_relative_to`] move a defective
    /// element's vertices.
    pub smoothing: RepairSmoothing,
    /// Whether the repair also smooths the creases it makes itself.
    pub creases: RepairCreases,
    /// How far around a defective element the repair smooths.
    pub rings: RepairRings,
}

impl Default for DefectOptions {
    fn default() -> Self {
        Self {
            area_ratio: 0.05,
            fold_angle: 2.6,
            smoothing: RepairSmoothing::default(),
            creases: RepairCreases::default(),
            rings: RepairRings::default(),
        }
    }
}

/// What the repair does about hinges its own smoothing creases.
///
/// Umbrella smoothing next to slivers can crease hinges that were flat:
/// on FAUST `tr_reg_000` (faces with smallest angles of 0.4–5° near
/// vertices 5013, 5014, 5228) the repair of the fold on edge 15573 turned
/// the hinges on edges 12819 and 16517 from 2.7° and −7.5° to 115° and
/// 124°, below the fold threshold but of the opposite sign to
/// `tr_reg_003`'s, so the `K = 8` geodesic between the two turned them
/// through the flat fold (its first segment costing 4× the others).
///
/// Why [`RepairCreases::Ignored`] stays the default, measured on the shared
/// sets in session 25 (`cargo run --release -p shell-pca --example
/// repair_displacement`; the repair's default thresholds and 10 rounds;
/// "creases": hinges left beyond a right angle that the input had within
/// one; displacement in mean edge lengths of the shape):
///
/// | set | vertices moved | mean / max displacement | creases left | defects left |
/// | --- | --- | --- | --- | --- |
/// | FAUST 10 | 1003 → 2842 | 0.41 / 1.82 → 0.78 / 2.16 | 117 → 319 | 1 → 403 |
/// | horse gallop (49) | 2946 → 7246 | 0.88 / 3.27 → 0.84 / 3.89 | 252 → 0 | 0 → 0 |
/// | face poses (10) | 7594 → 10804 | 5.54 / 79.2 → 4.41 / 81.3 | 541 → 0 | 199 → 115 |
/// | crane (40) | 2905 → 5568 | 0.60 / 2.23 → 0.56 / 2.37 | 252 → 59 | 313 → 449 |
/// | cat poses (10) | 4005 → 7698 | 1.07 / 7.89 → 1.18 / 8.26 | 309 → 54 | 53 → 109 |
/// | elephant (6) | 352 → 580 | 0.55 / 1.47 → 0.62 / 1.87 | 20 → 2 | 0 → 2 |
/// | ICT faces (5) | 154 → 542 | 0.59 / 3.00 → 0.52 / 3.68 | 19 → 13 | 0 → 13 |
/// | cactus (19) | 24 → 47 | 0.46 / 1.35 → 0.51 / 1.75 | 1 → 0 | 0 → 0 |
///
/// Smoothing the creases removes most of them on six sets, but on FAUST,
/// whose registrations have slivers next to the folds, the widening rings
/// of umbrella smoothing make new ones faster than they flatten (a hinge
/// at 7° in `tr_reg_000` turned to 116°), and 403 defects are left in ten
/// rounds against 1. (The FAUST `K = 8` geodesics it speeds up, see
/// [`crate::geodesic::GeodesicInit::ElasticAveragesFromMidpoints`], are
/// between shapes repaired differently.)
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RepairCreases {
    /// Only the input criterion ([`find_defects`]) decides what is
    /// repaired (the behaviour before this option existed).
    #[default]
    Ignored,
    /// A hinge that the repair turned beyond a right angle (`|θ| > π/2`)
    /// where the input had it within one is a defect
    /// ([`Defect::CreasedByRepair`]) and smoothed in the next round, like
    /// the input's defects.
    Smoothed,
}

/// Where a repaired vertex goes in each Jacobi sweep of the repair (three
/// sweeps per round over the defective elements' vertices, with their
/// 1-ring from round 2 and 2-ring from round 3).
///
/// Measured on the shared sets (10 rounds, default thresholds; "slivers":
/// faces below 0.05 of their area in the same shape before the repair,
/// "left": defects found afterwards):
///
/// | set | umbrella: slivers / left | detail: slivers / left |
/// | --- | --- | --- |
/// | `sumner-face-poses` (10 shapes) | 1334 in 9 shapes / 199 | 11 in 6 / 871 |
/// | `vlasic-crane-40` | 120 in 16 / 313 | 5 in 4 / 280 |
/// | `faust-registrations-subset` (10) | 2 in 2 / 1 | 1 in 1 / 36 |
/// | `goast-cactus` | 0 / 0 (2 rounds) | 0 / 0 (1 round) |
///
/// The defects are judged relative to the (repaired) others, so the
/// umbrella's slivers, made alike in every face pose, are not among them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RepairSmoothing {
    /// The average of its neighbours (umbrella smoothing). Unfolds folded
    /// hinges reliably, but flattens a strip of small triangles between
    /// larger ones (a face's lips) into slivers, which then dominate a
    /// Shell model of the repaired set as collapsed faces would.
    #[default]
    Umbrella,
    /// The average of its neighbours plus the detail the other shapes have
    /// there (`δ_v = r_v − mean_{u∼v} r_u`, component-wise median over the
    /// others `r`, each turned onto the shape by the rotation that aligns
    /// its patch boundary to the shape's, Kabsch), so the patch takes the
    /// others' local form. Keeps the triangles' areas; leaves more hinges
    /// folded where the others' detail is itself creased.
    Detail,
}

/// How far around a defective element the repair smooths.
///
/// A few Jacobi sweeps of umbrella smoothing over the same vertices
/// converge to the patch's harmonic fill of its fixed boundary: where that
/// boundary itself holds the defect, more rounds of the same patch change
/// nothing. FAUST `tr_reg_003` → `tr_reg_025` (the pair judged against
/// each other, as `geodesic --defects repair` does): from round 6 on the
/// same 133 and 150 vertices moved, and four defects of `tr_reg_025` were
/// left after 10 rounds, among them face 2269 collapsed to 4.8e-2 of its
/// usual area, whose vertices then carried most of the geodesic's
/// gradient (the `K = 8` level's CG ≈ 70 iterations a step, 82–88 s).
///
/// Measured with 10 rounds, the default thresholds and umbrella smoothing
/// (session 37; "moved": vertices moved in both shapes or the whole set):
///
/// | input | `Fixed`: moved / defects left | `WidenWhenStuck` |
/// | --- | --- | --- |
/// | 13 FAUST pairs (`geodesic` ends) | 11 defects left in 5 pairs | 3 in 1 pair (`063 → 095`); largest move 0.031 → 0.045 m |
/// | `003 → 025`, `K = 8` geodesic | 34 iterations, 2357 CG, 82.5 s | 24 iterations, 78 CG, 15.2 s |
/// | the 13 pairs' `K = 8` geodesics | 222 iterations, 257.4 s | 178 iterations, 167.7 s |
/// | FAUST set (10 shapes) | 1003 moved / 1 | 1586 / 94 |
/// | `vlasic-crane-40` | 2905 / 313 | 9764 / 371 |
/// | `sumner-cat-poses` | 4005 / 53 | 5000 / 65 |
/// | `sumner-face-poses` | 7594 / 199 | 8291 / 190 |
/// | horse, elephant, ICT faces, cactus | no defects left either way | 1.2–5.3× the vertices moved |
///
/// In a set every shape is judged against the median of the others, and
/// wider umbrella patches in many shapes at once make new defects faster
/// than they remove old ones; so `Fixed` stays the default, and
/// `WidenWhenStuck` is for pairs (`geodesic` and `shoot` ends).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RepairRings {
    /// The defective elements' vertices in round 1, with their 1-ring in
    /// round 2 and their 2-ring from round 3 on.
    #[default]
    Fixed,
    /// As `Fixed`, with one ring more (up to six) after each round that
    /// did not lower the shape's number of defects.
    WidenWhenStuck,
}

/// One defect, with the data needed to find it in the file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Defect {
    /// Face `face` (vertices `vertices`, 0-based) of shape `shape` has
    /// `area_ratio` times its median share of the surface area.
    CollapsedFace {
        /// Index of the shape in the set.
        shape: usize,
        /// Face index.
        face: usize,
        /// Its vertices.
        vertices: [usize; 3],
        /// Area share relative to its median over the other shapes.
        area_ratio: f64,
    },
    /// The hinge on edge `vertices` of shape `shape` has dihedral angle
    /// `angle` while its median over the other shapes is `median_angle`
    /// (radians).
    FoldedHinge {
        /// Index of the shape in the set.
        shape: usize,
        /// Hinge index ([`Topology::hinges`]).
        hinge: usize,
        /// Edge index.
        edge: usize,
        /// The edge's two vertices.
        vertices: [usize; 2],
        /// Dihedral angle in this shape.
        angle: f64,
        /// Median dihedral angle of this hinge over the set.
        median_angle: f64,
    },
    /// The repair turned the hinge on edge `vertices` of shape `shape` to
    /// `angle`, beyond a right angle, from `input_angle` within one
    /// (radians; [`RepairCreases::Smoothed`]).
    CreasedByRepair {
        /// Index of the shape in the set.
        shape: usize,
        /// Hinge index ([`Topology::hinges`]).
        hinge: usize,
        /// Edge index.
        edge: usize,
        /// The edge's two vertices.
        vertices: [usize; 2],
        /// Dihedral angle after the last repair round.
        angle: f64,
        /// Dihedral angle in the input shape.
        input_angle: f64,
    },
}

impl Defect {
    /// The shape the defect is in.
    pub fn shape(&self) -> usize {
        match *self {
            Defect::CollapsedFace { shape, .. }
            | Defect::FoldedHinge { shape, .. }
            | Defect::CreasedByRepair { shape, .. } => shape,
        }
    }

    /// A severity for ordering, larger is worse: `1/area_ratio` for a face,
    /// `1/(π − |angle|)` for a hinge (both grow without bound as the
    /// element degenerates).
    pub fn severity(&self) -> f64 {
        match *self {
            Defect::CollapsedFace { area_ratio, .. } => 1.0 / area_ratio.max(f64::MIN_POSITIVE),
            Defect::FoldedHinge { angle, .. } | Defect::CreasedByRepair { angle, .. } => {
                1.0 / (std::f64::consts::PI - angle.abs()).max(f64::MIN_POSITIVE)
            }
        }
    }
}

impl std::fmt::Display for Defect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Defect::CollapsedFace {
                face,
                vertices,
                area_ratio,
                ..
            } => write!(
                f,
                "face {face} (vertices {} {} {}) collapsed to {:.2e} of its usual area",
                vertices[0], vertices[1], vertices[2], area_ratio
            ),
            Defect::FoldedHinge {
                edge,
                vertices,
                angle,
                median_angle,
                ..
            } => write!(
                f,
                "hinge on edge {edge} (vertices {} {}) folded to {:.0}° (median over the other shapes {:.0}°)",
                vertices[0],
                vertices[1],
                angle.to_degrees(),
                median_angle.to_degrees()
            ),
            Defect::CreasedByRepair {
                edge,
                vertices,
                angle,
                input_angle,
                ..
            } => write!(
                f,
                "hinge on edge {edge} (vertices {} {}) creased to {:.0}° by the repair (input {:.0}°)",
                vertices[0],
                vertices[1],
                angle.to_degrees(),
                input_angle.to_degrees()
            ),
        }
    }
}

/// One element's values over the set, sorted once, with the median of
/// every shape's *others* (the leave-one-out median) in O(1) each.
struct LeaveOneOut {
    values: Vec<f64>,
    /// Shape indices in ascending order of their values.
    order: Vec<usize>,
    /// `rank[shape]`: its position in `order`.
    rank: Vec<usize>,
    sorted: Vec<f64>,
}

impl LeaveOneOut {
    fn new(m: usize) -> Self {
        Self {
            values: vec![0.0; m],
            order: (0..m).collect(),
            rank: vec![0; m],
            sorted: vec![0.0; m],
        }
    }

    fn set(&mut self, values: impl Iterator<Item = f64>) {
        for (v, x) in self.values.iter_mut().zip(values) {
            *v = x;
        }
        let values = &self.values;
        self.order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
        for (r, &shape) in self.order.iter().enumerate() {
            self.rank[shape] = r;
            self.sorted[r] = values[shape];
        }
    }

    /// The median of every value but `shape`'s (at least two values).
    fn median_without(&self, shape: usize) -> f64 {
        let skip = self.rank[shape];
        let at = |i: usize| self.sorted[if i < skip { i } else { i + 1 }];
        sorted_median(self.sorted.len() - 1, at)
    }
}

/// The median of `n ≥ 1` ascending values read through `at` (the mean of
/// the middle two for even `n`).
fn sorted_median(n: usize, at: impl Fn(usize) -> f64) -> f64 {
    if n % 2 == 1 {
        at(n / 2)
    } else {
        0.5 * (at(n / 2 - 1) + at(n / 2))
    }
}

/// Every defect of `shapes` (positions of `topology`'s vertices), worst
/// first. Empty for a clean set; a set of one shape has nothing to be
/// compared with, so none.
pub fn find_defects(
    topology: &Topology,
    shapes: &[&[f64]],
    options: &DefectOptions,
) -> Vec<Defect> {
    let m = shapes.len();
    let mut out = Vec::new();
    if m == 0 {
        return out;
    }
    let shares: Vec<Vec<f64>> = shapes
        .iter()
        .map(|s| {
            let a = face_areas(topology, s);
            let total: f64 = a.iter().sum();
            a.into_iter().map(|x| x / total).collect()
        })
        .collect();
    let angles: Vec<Vec<f64>> = shapes
        .iter()
        .map(|s| hinge_dihedral_angles(topology, s))
        .collect();
    if m < 2 {
        return out;
    }
    let mut column = LeaveOneOut::new(m);
    for (face, tri) in topology.faces().iter().enumerate() {
        column.set(shares.iter().map(|s| s[face]));
        for (shape, s) in shares.iter().enumerate() {
            let ratio = s[face] / column.median_without(shape);
            if ratio < options.area_ratio {
                out.push(Defect::CollapsedFace {
                    shape,
                    face,
                    vertices: tri.map(|v| v as usize),
                    area_ratio: ratio,
                });
            }
        }
    }
    let half_pi = std::f64::consts::FRAC_PI_2;
    for (k, hinge) in topology.hinges().iter().enumerate() {
        column.set(angles.iter().map(|a| a[k]));
        for (shape, a) in angles.iter().enumerate() {
            let angle = a[k];
            let med = column.median_without(shape);
            let beyond = angle.abs() > options.fold_angle && (angle - med).abs() > half_pi;
            let through_the_cut = angle * med < 0.0 && angle.abs() > half_pi && med.abs() > half_pi;
            if beyond || through_the_cut {
                let edge = hinge.edge as usize;
                out.push(Defect::FoldedHinge {
                    shape,
                    hinge: k,
                    edge,
                    vertices: topology.edges()[edge].map(|v| v as usize),
                    angle,
                    median_angle: med,
                });
            }
        }
    }
    out.sort_by(|a, b| b.severity().total_cmp(&a.severity()));
    out
}

/// Defects of a computed shape (an elastic mean, say) relative to the set
/// it came from: [`find_defects`] of `shapes` with `shape` appended, kept
/// for `shape` only (their `shape` index is `shapes.len()`). The elastic
/// mean can collapse a small triangle whose dihedral angles disagree
/// across the inputs even when no input is defective; this names it.
pub fn defects_relative_to(
    topology: &Topology,
    shapes: &[&[f64]],
    shape: &[f64],
    options: &DefectOptions,
) -> Vec<Defect> {
    let mut all = shapes.to_vec();
    all.push(shape);
    let m = shapes.len();
    find_defects(topology, &all, options)
        .into_iter()
        .filter(|d| d.shape() == m)
        .collect()
}

/// The shapes with at least one defect, ascending.
pub fn defective_shapes(defects: &[Defect]) -> Vec<usize> {
    let mut s: Vec<usize> = defects.iter().map(Defect::shape).collect();
    s.sort_unstable();
    s.dedup();
    s
}

impl Defect {
    /// The vertices of the defective element: a face's three, or for a
    /// hinge its edge's two and the two opposite vertices.
    fn element_vertices(&self, topology: &Topology) -> Vec<usize> {
        match *self {
            Defect::CollapsedFace { vertices, .. } => vertices.to_vec(),
            Defect::FoldedHinge { hinge, .. } | Defect::CreasedByRepair { hinge, .. } => topology
                .hinges()[hinge]
                .vertices
                .iter()
                .map(|&v| v as usize)
                .collect(),
        }
    }
}

/// The hinges of `x` (shape index `shape`) that are now beyond a right
/// angle where `input` (its dihedral angles before the repair) had them
/// within one, and not already among `found`'s folded hinges
/// ([`RepairCreases::Smoothed`]).
fn repair_creases(
    topology: &Topology,
    shape: usize,
    input: &[f64],
    x: &[f64],
    found: &[Defect],
) -> Vec<Defect> {
    let half_pi = std::f64::consts::FRAC_PI_2;
    let folded: Vec<usize> = found
        .iter()
        .filter_map(|d| match *d {
            Defect::FoldedHinge {
                shape: s, hinge, ..
            } if s == shape => Some(hinge),
            _ => None,
        })
        .collect();
    hinge_dihedral_angles(topology, x)
        .into_iter()
        .zip(input)
        .enumerate()
        .filter(|&(k, (angle, &before))| {
            angle.abs() > half_pi && before.abs() <= half_pi && !folded.contains(&k)
        })
        .map(|(k, (angle, &input_angle))| {
            let edge = topology.hinges()[k].edge as usize;
            Defect::CreasedByRepair {
                shape,
                hinge: k,
                edge,
                vertices: topology.edges()[edge].map(|v| v as usize),
                angle,
                input_angle,
            }
        })
        .collect()
}

/// What [`repair_defects`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct RepairReport {
    /// Per shape, the vertices that were moved (ascending).
    pub moved: Vec<Vec<usize>>,
    /// Rounds of detection and smoothing.
    pub rounds: usize,
    /// Defects left after the last round (empty when all were repaired).
    pub remaining: Vec<Defect>,
}

/// Smoothing rounds the command line's `--defects repair` gives
/// [`repair_defects`].
pub const DEFAULT_REPAIR_ROUNDS: usize = 10;

/// The 1-ring neighbours of every vertex (from the edges).
fn vertex_neighbours(topology: &Topology) -> Vec<Vec<usize>> {
    let mut neighbours: Vec<Vec<usize>> = vec![Vec::new(); topology.vertex_count()];
    for e in topology.edges() {
        let (a, b) = (e[0] as usize, e[1] as usize);
        neighbours[a].push(b);
        neighbours[b].push(a);
    }
    neighbours
}

/// One round of repair of shape `x`: the vertices of its `defects` with
/// `rings` rings of their neighbours ([`repair_rings`]) moved as
/// `smoothing` says — to the average of their neighbours, plus for
/// [`RepairSmoothing::Detail`] the `others`' detail there
/// ([`patch_detail`]) — a few Jacobi sweeps over those vertices only.
/// Returns them (ascending).
fn smooth_round<'a>(
    topology: &Topology,
    neighbours: &[Vec<usize>],
    x: &mut [f64],
    others: &[&[f64]],
    smoothing: RepairSmoothing,
    defects: impl Iterator<Item = &'a Defect>,
    rings: usize,
) -> Vec<usize> {
    let mut verts: Vec<usize> = defects.flat_map(|d| d.element_vertices(topology)).collect();
    for _ in 0..rings {
        let ring: Vec<usize> = verts.iter().flat_map(|&v| neighbours[v].clone()).collect();
        verts.extend(ring);
    }
    verts.sort_unstable();
    verts.dedup();
    let detail = match smoothing {
        RepairSmoothing::Umbrella => vec![[0.0; 3]; verts.len()],
        RepairSmoothing::Detail => patch_detail(neighbours, others, x, &verts),
    };
    for _ in 0..3 {
        let old = x.to_vec();
        for (&v, delta) in verts.iter().zip(&detail) {
            let k = neighbours[v].len() as f64;
            for d in 0..3 {
                x[3 * v + d] =
                    neighbours[v].iter().map(|&u| old[3 * u + d]).sum::<f64>() / k + delta[d];
            }
        }
    }
    verts
}

/// The detail `δ_v` of [`RepairSmoothing::Detail`] for every vertex of
/// `verts` (ascending): per connected patch of `verts`, the rotation of
/// each other shape that best aligns its patch boundary (the patch's
/// neighbours outside it, which do not move) to `x`'s, and for each vertex
/// the component-wise median over the others of its rotated offset from
/// its neighbours' average (zero without others).
fn patch_detail(
    neighbours: &[Vec<usize>],
    others: &[&[f64]],
    x: &[f64],
    verts: &[usize],
) -> Vec<[f64; 3]> {
    let at = |p: &[f64], u: usize| Vector3::new(p[3 * u], p[3 * u + 1], p[3 * u + 2]);
    let inside = |u: usize| verts.binary_search(&u).ok();
    let mut detail = vec![[0.0; 3]; verts.len()];
    let mut seen = vec![false; verts.len()];
    for seed in 0..verts.len() {
        if seen[seed] {
            continue;
        }
        // The connected patch of `verts` around `seed` (indices into it).
        seen[seed] = true;
        let (mut stack, mut patch) = (vec![seed], Vec::new());
        while let Some(i) = stack.pop() {
            patch.push(i);
            for j in neighbours[verts[i]].iter().filter_map(|&u| inside(u)) {
                if !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        let mut frame: Vec<usize> = patch
            .iter()
            .flat_map(|&i| neighbours[verts[i]].iter().copied())
            .filter(|&u| inside(u).is_none())
            .collect();
        frame.sort_unstable();
        frame.dedup();
        if frame.len() < 3 {
            // The patch is (nearly) the whole shape: align the patch itself.
            frame = patch.iter().map(|&i| verts[i]).collect();
        }
        let gather =
            |p: &[f64]| -> Vec<f64> { frame.iter().flat_map(|&u| at(p, u).data.0[0]).collect() };
        let target = gather(x);
        let rotations: Vec<_> = others
            .iter()
            .map(|r| crate::align::rigid_alignment(&gather(r), &target).rotation)
            .collect();
        for &i in &patch {
            let v = verts[i];
            let k = neighbours[v].len() as f64;
            let offsets: Vec<Vector3<f64>> = others
                .iter()
                .zip(&rotations)
                .map(|(r, rotation)| {
                    let average = neighbours[v]
                        .iter()
                        .fold(Vector3::zeros(), |s, &u| s + at(r, u))
                        / k;
                    rotation * (at(r, v) - average)
                })
                .collect();
            detail[i] = std::array::from_fn(|d| median(offsets.iter().map(|o| o[d]).collect()));
        }
    }
    detail
}

/// The median of `values` (0 for none).
fn median(mut values: Vec<f64>) -> f64 {
    values.sort_unstable_by(f64::total_cmp);
    if values.is_empty() {
        0.0
    } else {
        sorted_median(values.len(), |i| values[i])
    }
}

/// Adds `verts` to the ascending, duplicate-free list `moved`.
fn merge_moved(moved: &mut Vec<usize>, verts: Vec<usize>) {
    moved.extend(verts);
    moved.sort_unstable();
    moved.dedup();
}

/// How many of `defects` each of `shapes` shapes has.
fn defects_per_shape(defects: &[Defect], shapes: usize) -> Vec<usize> {
    let mut count = vec![0; shapes];
    for d in defects {
        count[d.shape()] += 1;
    }
    count
}

/// The rings of neighbours smoothed with a shape's defective elements in
/// `round` (1-based), after `stalls` earlier rounds in which that shape's
/// number of defects did not fall: none in round 1, the 1-ring in round 2
/// and the 2-ring from round 3 (the neighbours may hold a fold in place),
/// and with [`RepairRings::WidenWhenStuck`] one ring more for each stalled
/// round, up to [`MAX_REPAIR_RINGS`].
fn repair_rings(rings: RepairRings, round: usize, stalls: usize) -> usize {
    let usual = round.saturating_sub(1).min(2);
    match rings {
        RepairRings::Fixed => usual,
        RepairRings::WidenWhenStuck => (usual + stalls).min(MAX_REPAIR_RINGS),
    }
}

/// The widest ring [`RepairRings::WidenWhenStuck`] smooths.
const MAX_REPAIR_RINGS: usize = 6;

/// Repairs defects in place by local smoothing: every vertex of a defective
/// element (and, in later rounds, rings of its neighbours as
/// `options.rings` says) is moved to the average of
/// its neighbours in that shape (plus the other shapes' detail there with
/// [`RepairSmoothing::Detail`], `options.smoothing`), then the set is
/// checked again, for at most
/// `max_rounds` rounds. Only those few vertices of the defective shapes
/// move; the rest of every shape is untouched. Returns what moved.
pub fn repair_defects(
    topology: &Topology,
    shapes: &mut [Vec<f64>],
    options: &DefectOptions,
    max_rounds: usize,
) -> RepairReport {
    let neighbours = vertex_neighbours(topology);
    let mut moved: Vec<Vec<usize>> = vec![Vec::new(); shapes.len()];
    let mut rounds = 0;
    let input: Vec<Vec<f64>> = match options.creases {
        RepairCreases::Ignored => Vec::new(),
        RepairCreases::Smoothed => shapes
            .iter()
            .map(|s| hinge_dihedral_angles(topology, s))
            .collect(),
    };
    let find = |shapes: &[Vec<f64>]| {
        let refs: Vec<&[f64]> = shapes.iter().map(Vec::as_slice).collect();
        let mut found = find_defects(topology, &refs, options);
        for (shape, angles) in input.iter().enumerate() {
            found.extend(repair_creases(
                topology,
                shape,
                angles,
                &shapes[shape],
                &found,
            ));
        }
        found
    };
    let mut defects = find(shapes);
    let mut stalls = vec![0usize; shapes.len()];
    while !defects.is_empty() && rounds < max_rounds {
        rounds += 1;
        for shape in defective_shapes(&defects) {
            let mine = defects.iter().filter(|d| d.shape() == shape);
            let (before, rest) = shapes.split_at_mut(shape);
            let (x, after) = rest.split_first_mut().expect("a defective shape exists");
            let others: Vec<&[f64]> = before
                .iter()
                .chain(after.iter())
                .map(Vec::as_slice)
                .collect();
            let verts = smooth_round(
                topology,
                &neighbours,
                x,
                &others,
                options.smoothing,
                mine,
                repair_rings(options.rings, rounds, stalls[shape]),
            );
            merge_moved(&mut moved[shape], verts);
        }
        let before = defects_per_shape(&defects, shapes.len());
        defects = find(shapes);
        let after = defects_per_shape(&defects, shapes.len());
        for ((stall, b), a) in stalls.iter_mut().zip(before).zip(after) {
            if b > 0 && a >= b {
                *stall += 1;
            }
        }
    }
    RepairReport {
        moved,
        rounds,
        remaining: defects,
    }
}

/// [`repair_defects`] for one shape judged against fixed `references` (a
/// model's mean, say: a shape to be projected onto a model built from
/// repaired inputs must be repaired the same way, or its defects dominate
/// the projection), by [`defects_relative_to`]; only `shape` moves. The
/// report has one entry in `moved`; `remaining` are `shape`'s defects left
/// (their `shape` index is `references.len()`).
pub fn repair_relative_to(
    topology: &Topology,
    references: &[&[f64]],
    shape: &mut [f64],
    options: &DefectOptions,
    max_rounds: usize,
) -> RepairReport {
    let neighbours = vertex_neighbours(topology);
    let mut moved = Vec::new();
    let mut rounds = 0;
    let input = (options.creases == RepairCreases::Smoothed)
        .then(|| hinge_dihedral_angles(topology, shape));
    let find = |shape: &[f64]| {
        let mut found = defects_relative_to(topology, references, shape, options);
        if let Some(angles) = &input {
            let creases = repair_creases(topology, references.len(), angles, shape, &found);
            found.extend(creases);
        }
        found
    };
    let mut defects = find(shape);
    let mut stalls = 0;
    while !defects.is_empty() && rounds < max_rounds {
        rounds += 1;
        let verts = smooth_round(
            topology,
            &neighbours,
            shape,
            references,
            options.smoothing,
            defects.iter(),
            repair_rings(options.rings, rounds, stalls),
        );
        merge_moved(&mut moved, verts);
        let before = defects.len();
        defects = find(shape);
        if defects.len() >= before {
            stalls += 1;
        }
    }
    RepairReport {
        moved: vec![moved],
        rounds,
        remaining: defects,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic;

    #[test]
    fn the_rings_widen_only_when_asked_and_stuck() {
        for stalls in [0, 3] {
            let fixed: Vec<usize> = (1..=5)
                .map(|round| repair_rings(RepairRings::Fixed, round, stalls))
                .collect();
            assert_eq!(fixed, [0, 1, 2, 2, 2], "{stalls} stalls");
        }
        let widened = |round, stalls| repair_rings(RepairRings::WidenWhenStuck, round, stalls);
        assert_eq!(widened(1, 0), 0);
        assert_eq!(widened(4, 0), 2);
        assert_eq!(widened(2, 1), 2);
        assert_eq!(widened(5, 2), 4);
        assert_eq!(widened(10, 9), MAX_REPAIR_RINGS);
    }

    fn grid() -> (Topology, Vec<f64>) {
        let (x, faces) = synthetic::grid(6, 6, 1.0, 1.0);
        let topo = Topology::new(x.len() / 3, &faces).unwrap();
        (topo, x)
    }

    /// `x` with the first vertex of `face` moved onto the midpoint of the
    /// face's other two (lifted by `lift` out of the plane): that face
    /// collapses. Returns the shape and the moved vertex.
    fn collapse(topo: &Topology, x: &[f64], face: usize, lift: f64) -> (Vec<f64>, usize) {
        let [a, b, c] = topo.faces()[face].map(|v| v as usize);
        let mut bad = x.to_vec();
        for d in 0..3 {
            bad[3 * a + d] = 0.5 * (x[3 * b + d] + x[3 * c + d]);
        }
        bad[3 * a + 2] += lift;
        (bad, a)
    }

    #[test]
    fn clean_sets_have_no_defects() {
        let (topo, x) = grid();
        // Bent copies: a smooth bend of every shape is not a defect.
        let shapes: Vec<Vec<f64>> = (0..4)
            .map(|k| {
                let b = 0.3 * k as f64;
                x.chunks(3)
                    .flat_map(|p| [p[0], p[1], b * p[0] * p[0]])
                    .collect()
            })
            .collect();
        let refs: Vec<&[f64]> = shapes.iter().map(Vec::as_slice).collect();
        assert!(find_defects(&topo, &refs, &DefectOptions::default()).is_empty());
    }

    #[test]
    fn a_face_collapsed_in_one_shape_is_named() {
        let (topo, x) = grid();
        let face = 17;
        // Collapsed in shape 2 only.
        let (bad, _) = collapse(&topo, &x, face, 1e-4);
        let shapes = [x.clone(), x.clone(), bad, x.clone()];
        let refs: Vec<&[f64]> = shapes.iter().map(Vec::as_slice).collect();
        let defects = find_defects(&topo, &refs, &DefectOptions::default());
        assert!(!defects.is_empty());
        assert_eq!(defective_shapes(&defects), vec![2]);
        assert!(defects.iter().any(|d| matches!(
            d,
            Defect::CollapsedFace { face: f, area_ratio, .. } if *f == face && *area_ratio < 1e-2
        )));
        assert!(defects[0].to_string().contains("collapsed"));
    }

    /// The grid `x` folded along `x = 0.5` by `angle` (radians of dihedral).
    fn folded(x: &[f64], angle: f64) -> Vec<f64> {
        x.chunks(3)
            .flat_map(|p| {
                if p[0] <= 0.5 + 1e-12 {
                    [p[0], p[1], 0.0]
                } else {
                    let r = p[0] - 0.5;
                    [0.5 + r * angle.cos(), p[1], r * angle.sin()]
                }
            })
            .collect()
    }

    #[test]
    fn a_hinge_folded_in_one_shape_is_named_and_a_common_crease_is_not() {
        let (topo, x) = grid();
        let fold = |angle: f64| folded(&x, angle);
        let shapes = [fold(0.1), fold(0.2), fold(2.9), fold(0.15)];
        let refs: Vec<&[f64]> = shapes.iter().map(Vec::as_slice).collect();
        let defects = find_defects(&topo, &refs, &DefectOptions::default());
        assert_eq!(defective_shapes(&defects), vec![2]);
        assert!(
            defects
                .iter()
                .all(|d| matches!(d, Defect::FoldedHinge { angle, .. } if angle.abs() > 2.8))
        );
        // The same sharp crease in every shape is the shape, not a defect.
        let shapes = [fold(2.9), fold(2.85), fold(2.95)];
        let refs: Vec<&[f64]> = shapes.iter().map(Vec::as_slice).collect();
        assert!(find_defects(&topo, &refs, &DefectOptions::default()).is_empty());
        // Creased the other way round beyond a right angle (FAUST, session
        // 5): a defect though below `fold_angle`; a crease that changes sign
        // near flat, or stays on one side, is not.
        let shapes = [fold(2.4), fold(2.3), fold(-2.4), fold(2.5)];
        let refs: Vec<&[f64]> = shapes.iter().map(Vec::as_slice).collect();
        let defects = find_defects(&topo, &refs, &DefectOptions::default());
        assert_eq!(defective_shapes(&defects), vec![2]);
        assert!(defects.iter().all(
            |d| matches!(d, Defect::FoldedHinge { angle, median_angle, .. } if angle * median_angle < 0.0 && angle.abs() > 2.3 && median_angle.abs() > 2.25)
        ));
        for shapes in [
            [fold(0.4), fold(0.3), fold(-0.4), fold(0.5)],
            [fold(2.4), fold(1.7), fold(1.9), fold(2.5)],
        ] {
            let refs: Vec<&[f64]> = shapes.iter().map(Vec::as_slice).collect();
            assert!(find_defects(&topo, &refs, &DefectOptions::default()).is_empty());
        }
    }

    /// Issue 7: a strip of thin triangles between larger ones (as at a
    /// face's lips), one of its faces collapsed in shape 0 of four; the
    /// others are the clean shape rigidly moved. The others' detail, turned
    /// by each one's patch-boundary rotation, puts the clean shape back
    /// (umbrella smoothing only moves the vertices to their neighbours'
    /// average, here a third of a row away).
    #[test]
    fn issue_7_detail_repair_restores_a_thin_strip_from_rigidly_moved_others() {
        let (x, faces) = synthetic::grid(6, 6, 1.0, 1.0);
        let topo = Topology::new(x.len() / 3, &faces).unwrap();
        // Rows at y = 0, 1, 2, 3, 3.05, 4.05, 5.05 (sixths): row 3 is thin;
        // a gentle bend so the shape is not planar.
        let clean: Vec<f64> = x
            .chunks(3)
            .flat_map(|p| {
                let j = (6.0 * p[1]).round();
                let y = (j + if j >= 4.0 { 0.05 - 1.0 } else { 0.0 }) / 6.0;
                [p[0], y, 0.3 * p[0] * p[0]]
            })
            .collect();
        let strip_face = 2 * (3 * 6 + 2);
        let (bad, _) = collapse(&topo, &clean, strip_face, 1e-5);
        let moved = |k: f64| {
            let motion = crate::align::RigidMotion {
                rotation: nalgebra::Rotation3::from_euler_angles(0.3 * k, -0.2 * k, 0.5 * k),
                translation: Vector3::new(k, -2.0 * k, 0.5),
            };
            motion.apply(&clean)
        };
        let area_ratios = |smoothing| {
            let mut shapes = vec![bad.clone(), moved(1.0), moved(2.0), moved(3.0)];
            let options = DefectOptions {
                smoothing,
                ..Default::default()
            };
            let report = repair_defects(&topo, &mut shapes, &options, DEFAULT_REPAIR_ROUNDS);
            let (before, after) = (face_areas(&topo, &clean), face_areas(&topo, &shapes[0]));
            let worst = before
                .iter()
                .zip(&after)
                .map(|(a, b)| b / a)
                .fold(f64::INFINITY, f64::min);
            (worst, shapes.swap_remove(0), report)
        };
        let (umbrella, smoothed, _) = area_ratios(RepairSmoothing::Umbrella);
        let (detail, repaired, report) = area_ratios(RepairSmoothing::Detail);
        assert!(report.remaining.is_empty(), "{:?}", report.remaining);
        assert!(detail > 0.95, "detail: worst area ratio {detail}");
        // The clean shape is back to a fraction of the strip's width
        // (0.05 / 6), far closer than the umbrella's.
        let err = crate::align::rms_distance(&repaired, &clean);
        let umbrella_err = crate::align::rms_distance(&smoothed, &clean);
        assert!(
            err < 1e-3 && err < 0.05 * umbrella_err,
            "rms {err} vs umbrella {umbrella_err}"
        );
        assert!(umbrella < detail);
    }

    /// A pair: the median of the other shape, not the midpoint of both
    /// (FAUST `tr_reg_000` → `tr_reg_003`: one hinge creased to 163° in the
    /// first, nearly flat in the second, was missed by the midpoint).
    #[test]
    fn a_hinge_folded_in_one_shape_of_a_pair_is_named() {
        let (topo, x) = grid();
        let shapes = [folded(&x, 0.16), folded(&x, 2.84)];
        let refs: Vec<&[f64]> = shapes.iter().map(Vec::as_slice).collect();
        let defects = find_defects(&topo, &refs, &DefectOptions::default());
        assert_eq!(defective_shapes(&defects), vec![1]);
        assert!(defects.iter().all(
            |d| matches!(d, Defect::FoldedHinge { median_angle, .. } if (median_angle.abs() - 0.16).abs() < 1e-9)
        ));
    }

    #[test]
    fn leave_one_out_medians_equal_the_median_of_the_others() {
        let values = [3.0, -1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0];
        for m in 2..=values.len() {
            let mut l = LeaveOneOut::new(m);
            l.set(values[..m].iter().copied());
            for skip in 0..m {
                let mut others: Vec<f64> =
                    (0..m).filter(|&i| i != skip).map(|i| values[i]).collect();
                others.sort_by(f64::total_cmp);
                let k = others.len();
                let expected = if k % 2 == 1 {
                    others[k / 2]
                } else {
                    0.5 * (others[k / 2 - 1] + others[k / 2])
                };
                assert_eq!(l.median_without(skip), expected, "m = {m}, without {skip}");
            }
        }
    }

    #[test]
    fn a_defect_of_a_computed_shape_is_named_against_its_set() {
        let (topo, x) = grid();
        let (mean, _) = collapse(&topo, &x, 5, 1e-6);
        let set = [x.as_slice(), x.as_slice(), x.as_slice()];
        let o = DefectOptions::default();
        let found = defects_relative_to(&topo, &set, &mean, &o);
        assert!(!found.is_empty());
        assert!(found.iter().all(|d| d.shape() == 3));
        assert!(defects_relative_to(&topo, &set, &x, &o).is_empty());
    }

    #[test]
    fn repair_smooths_only_the_defect_and_removes_it() {
        let (topo, x) = grid();
        let (bad, a) = collapse(&topo, &x, 17, 1e-5);
        let mut shapes = vec![x.clone(), bad, x.clone()];
        let options = DefectOptions::default();
        let report = repair_defects(&topo, &mut shapes, &options, 10);
        assert!(report.remaining.is_empty(), "{:?}", report.remaining);
        assert!(report.rounds >= 1);
        assert!(report.moved[0].is_empty() && report.moved[2].is_empty());
        assert!(report.moved[1].contains(&a));
        // Clean shapes untouched; in the repaired one only the moved
        // vertices changed.
        assert_eq!(shapes[0], x);
        for v in 0..topo.vertex_count() {
            if !report.moved[1].contains(&v) {
                assert_eq!(
                    &shapes[1][3 * v..3 * v + 3],
                    &x[3 * v..3 * v + 3],
                    "vertex {v}"
                );
            }
        }
        let refs: Vec<&[f64]> = shapes.iter().map(Vec::as_slice).collect();
        assert!(find_defects(&topo, &refs, &options).is_empty());
    }

    /// A shape to be projected onto a model, repaired against the model's
    /// mean alone: its collapsed face and folded hinge go, only their
    /// vertices (and rings) move.
    #[test]
    fn a_shape_is_repaired_against_fixed_references() {
        let (topo, x) = grid();
        let (collapsed, a) = collapse(&topo, &x, 17, 1e-5);
        let mut shape = folded(&collapsed, 2.9);
        let options = DefectOptions::default();
        let before = defects_relative_to(&topo, &[&x], &shape, &options);
        assert!(
            before
                .iter()
                .any(|d| matches!(d, Defect::CollapsedFace { .. }))
                && before
                    .iter()
                    .any(|d| matches!(d, Defect::FoldedHinge { .. })),
            "{before:?}"
        );
        let original = shape.clone();
        let report = repair_relative_to(&topo, &[&x], &mut shape, &options, 10);
        assert!(report.remaining.is_empty(), "{:?}", report.remaining);
        assert!(defects_relative_to(&topo, &[&x], &shape, &options).is_empty());
        let moved = &report.moved[0];
        assert!(moved.contains(&a));
        assert!(moved.len() < topo.vertex_count() / 2, "{moved:?}");
        for v in (0..topo.vertex_count()).filter(|v| !moved.contains(v)) {
            assert_eq!(&shape[3 * v..3 * v + 3], &original[3 * v..3 * v + 3]);
        }
    }
}

//! `shellpca check` and the `--defects` policy of the commands that solve
//! on a set (see `shell_pca::defects` for why collapsed faces and folded
//! hinges ruin a Shell model).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;
use shell_energy::Topology;
use shell_pca::defects::{
    Defect, DefectOptions, RepairCreases, RepairRings, RepairSmoothing, defective_shapes,
    find_defects,
};
use shell_pca::io::MeshSet;

/// What a command does with shapes that have defects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DefectPolicy {
    /// Stop with an error naming every defective shape and its worst defect.
    Error,
    /// Print the defects and go on with every shape.
    Warn,
    /// Print the defects and leave those shapes out.
    Exclude,
    /// Smooth the few vertices of each defective element in its shape
    /// (1-ring averages, with the other shapes' detail under
    /// `--repair-smoothing detail`, repeated until no defect is left, at
    /// most 10 rounds) and go on with every shape.
    Repair,
}

/// Where `--defects repair` moves a defective element's vertices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RepairSmoothingArg {
    /// The average of their neighbours: unfolds hinges reliably, but turns
    /// a strip of thin triangles (a face's lips) into slivers.
    Umbrella,
    /// The average of their neighbours plus the other shapes' local detail
    /// there (median, rotated onto the shape): keeps the triangles' areas,
    /// leaves more hinges folded where the others are creased.
    Detail,
}

impl From<RepairSmoothingArg> for RepairSmoothing {
    fn from(a: RepairSmoothingArg) -> Self {
        match a {
            RepairSmoothingArg::Umbrella => Self::Umbrella,
            RepairSmoothingArg::Detail => Self::Detail,
        }
    }
}

/// What `--defects repair` does about the creases its smoothing makes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RepairCreasesArg {
    /// Only the defects `check` finds are repaired.
    Ignored,
    /// A hinge the smoothing turned beyond a right angle, where the input
    /// had it within one, is smoothed in the next round too (umbrella
    /// smoothing next to slivers creases flat hinges: FAUST `tr_reg_000`).
    Smoothed,
}

impl From<RepairCreasesArg> for RepairCreases {
    fn from(a: RepairCreasesArg) -> Self {
        match a {
            RepairCreasesArg::Ignored => Self::Ignored,
            RepairCreasesArg::Smoothed => Self::Smoothed,
        }
    }
}

/// How far around a defective element `--defects repair` smooths.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RepairRingsArg {
    /// The element's vertices, with their 1-ring in round 2 and their
    /// 2-ring from round 3.
    Fixed,
    /// As fixed, one ring more (up to six) after each round that did not
    /// lower the shape's number of defects: the default for the two ends
    /// of a geodesic or a shooting step (FAUST `tr_reg_003 → tr_reg_025`:
    /// no defect left instead of four, the `K = 8` geodesic 82 → 15 s); in
    /// larger sets it leaves more defects than it removes.
    WidenWhenStuck,
}

impl From<RepairRingsArg> for RepairRings {
    fn from(a: RepairRingsArg) -> Self {
        match a {
            RepairRingsArg::Fixed => Self::Fixed,
            RepairRingsArg::WidenWhenStuck => Self::WidenWhenStuck,
        }
    }
}

/// Smoothing rounds of `--defects repair`.
const REPAIR_ROUNDS: usize = shell_pca::defects::DEFAULT_REPAIR_ROUNDS;

/// The thresholds of `shellpca check` and `--defects`.
#[derive(Debug, Args)]
pub struct DefectThresholds {
    /// A face is collapsed below this fraction of its median area share.
    #[arg(long, default_value_t = DefectOptions::default().area_ratio)]
    pub collapse_ratio: f64,
    /// A hinge is folded beyond this dihedral angle (degrees), when it is
    /// more than 90° from its median over the other shapes.
    #[arg(long, default_value_t = DefectOptions::default().fold_angle.to_degrees().round())]
    pub fold_degrees: f64,
    /// Where `--defects repair` moves the vertices of a defective element.
    #[arg(long, value_enum, default_value_t = RepairSmoothingArg::Umbrella)]
    pub repair_smoothing: RepairSmoothingArg,
    /// Whether `--defects repair` also smooths the creases it makes.
    #[arg(long, value_enum, default_value_t = RepairCreasesArg::Ignored)]
    pub repair_creases: RepairCreasesArg,
    /// How far around a defective element `--defects repair` smooths.
    /// Default: widen-when-stuck for the two ends of a geodesic or a
    /// shooting step, fixed otherwise.
    #[arg(long, value_enum)]
    pub repair_rings: Option<RepairRingsArg>,
}

impl Default for DefectThresholds {
    /// The command line's defaults.
    fn default() -> Self {
        let o = DefectOptions::default();
        Self {
            collapse_ratio: o.area_ratio,
            fold_degrees: o.fold_angle.to_degrees().round(),
            repair_smoothing: RepairSmoothingArg::Umbrella,
            repair_creases: RepairCreasesArg::Ignored,
            repair_rings: None,
        }
    }
}

impl DefectThresholds {
    /// The library's options (the rings as given, else fixed).
    pub fn options(&self) -> DefectOptions {
        DefectOptions {
            area_ratio: self.collapse_ratio,
            fold_angle: self.fold_degrees.to_radians(),
            smoothing: self.repair_smoothing.into(),
            creases: self.repair_creases.into(),
            rings: self.repair_rings.map(Into::into).unwrap_or_default(),
        }
    }
}

/// The `--defects` flag and its thresholds.
#[derive(Debug, Default, Args)]
pub struct DefectArgs {
    /// Shapes in which a face collapses or a hinge folds back (see `shellpca
    /// check`): stop, warn and keep them, leave them out, or repair them
    /// by local smoothing. Default: error, except for a Euclidean model and
    /// the ends of a geodesic or a shooting step (warn). A shape projected
    /// onto a model is judged against the model's mean.
    #[arg(long, value_enum)]
    pub defects: Option<DefectPolicy>,
    #[command(flatten)]
    pub thresholds: DefectThresholds,
}

impl DefectPolicy {
    /// The flag's value.
    pub fn name(self) -> &'static str {
        match self {
            DefectPolicy::Error => "error",
            DefectPolicy::Warn => "warn",
            DefectPolicy::Exclude => "exclude",
            DefectPolicy::Repair => "repair",
        }
    }
}

impl DefectArgs {
    /// The policy given, or the default for `usage`.
    pub fn policy(&self, usage: SetUse) -> DefectPolicy {
        self.defects.unwrap_or(match usage {
            SetUse::Shell => DefectPolicy::Error,
            SetUse::Euclidean | SetUse::Path => DefectPolicy::Warn,
        })
    }

    fn options(&self) -> DefectOptions {
        self.thresholds.options()
    }

    /// [`Self::options`] with the repair's rings, where none were given,
    /// the default for `usage` (see [`RepairRingsArg`]).
    fn options_for(&self, usage: SetUse) -> DefectOptions {
        let mut options = self.options();
        if self.thresholds.repair_rings.is_none() && usage == SetUse::Path {
            options.rings = RepairRings::WidenWhenStuck;
        }
        options
    }
}

/// The defects grouped by shape (ascending; each group worst first, as
/// `find_defects` orders them).
fn by_shape(defects: &[Defect]) -> Vec<(usize, Vec<&Defect>)> {
    defective_shapes(defects)
        .into_iter()
        .map(|s| (s, defects.iter().filter(|d| d.shape() == s).collect()))
        .collect()
}

/// One line per defective shape: its file, the number of defects and the
/// worst one.
fn shape_lines(set: &MeshSet, defects: &[Defect]) -> Vec<String> {
    by_shape(defects)
        .into_iter()
        .map(|(s, mine)| {
            format!(
                "{}: {} defect{}, worst: {}",
                set.paths[s].display(),
                mine.len(),
                if mine.len() == 1 { "" } else { "s" },
                mine[0]
            )
        })
        .collect()
}

/// Whether the set feeds a Shell solve (defects dominate it) or only a
/// Euclidean model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetUse {
    /// An elastic mean, a Shell model or both kinds.
    Shell,
    /// A Euclidean model only.
    Euclidean,
    /// The two ends of a geodesic or a shooting step: defects there make
    /// the solve hard but leave it well posed.
    Path,
}

/// Applies `args`' policy to a loaded set: returns it unchanged (no
/// defects, or `warn`), without the defective shapes (`exclude`, which
/// must leave at least `min_shapes`), or an error (`error`).
pub fn apply_policy(
    set: MeshSet,
    args: &DefectArgs,
    usage: SetUse,
    min_shapes: usize,
) -> Result<MeshSet> {
    let defects = find_defects(&set.topology, &set.shape_slices(), &args.options());
    if defects.is_empty() {
        return Ok(set);
    }
    let bad = defective_shapes(&defects);
    let lines = shape_lines(&set, &defects);
    match args.policy(usage) {
        DefectPolicy::Error => anyhow::bail!(
            "{} of {} shapes have collapsed faces or folded hinges, which dominate a Shell model:\n  {}\n(`shellpca check` lists every defect; --defects exclude leaves these shapes out, --defects warn keeps them)",
            bad.len(),
            set.len(),
            lines.join("\n  ")
        ),
        DefectPolicy::Warn => {
            for l in &lines {
                eprintln!("warning: {l}");
            }
            Ok(set)
        }
        DefectPolicy::Exclude => {
            for l in &lines {
                eprintln!("excluded: {l}");
            }
            let kept = set.len() - bad.len();
            anyhow::ensure!(
                kept >= min_shapes,
                "only {kept} of {} shapes are free of defects, fewer than the {min_shapes} needed",
                set.len()
            );
            Ok(set.without_shapes(&bad))
        }
        DefectPolicy::Repair => {
            let mut set = set;
            let report = shell_pca::defects::repair_defects(
                &set.topology,
                &mut set.shapes,
                &args.options_for(usage),
                REPAIR_ROUNDS,
            );
            for (s, moved) in report.moved.iter().enumerate() {
                if !moved.is_empty() {
                    eprintln!(
                        "repaired: {}: {} vertices smoothed",
                        set.paths[s].display(),
                        moved.len()
                    );
                }
            }
            for l in shape_lines(&set, &report.remaining) {
                eprintln!("warning: not repaired in {REPAIR_ROUNDS} rounds: {l}");
            }
            Ok(set)
        }
    }
}

/// Applies `args`' policy to one `shape` (read from `path`) that is to be
/// projected onto a model with mean `mean`: its defects are judged against
/// the mean alone ([`shell_pca::defects::defects_relative_to`]). A model
/// built from repaired inputs sees an unrepaired shape's defects as its
/// largest components (measured: face pose `1.obj`, a training shape,
/// projects to 5.3σ on Shell mode 1 as it comes and to 0.73σ repaired).
/// Returns the shape, repaired for `repair`; `exclude` is an error (there
/// is only the one shape).
pub fn apply_policy_to_shape(
    mut shape: Vec<f64>,
    path: &Path,
    topology: &Topology,
    mean: &[f64],
    args: &DefectArgs,
    usage: SetUse,
) -> Result<Vec<f64>> {
    let options = args.options();
    let found = shell_pca::defects::defects_relative_to(topology, &[mean], &shape, &options);
    let Some(worst) = found.first() else {
        return Ok(shape);
    };
    let summary = format!(
        "{}: {} defect{} relative to the model's mean, worst: {worst}",
        path.display(),
        found.len(),
        if found.len() == 1 { "" } else { "s" }
    );
    match args.policy(usage) {
        DefectPolicy::Error => anyhow::bail!(
            "{summary}
(they would dominate the projection: --defects repair smooths them as `build --defects repair` does, --defects warn keeps them)"
        ),
        DefectPolicy::Exclude => anyhow::bail!(
            "{summary}
(--defects exclude cannot leave out the only shape: use repair or warn)"
        ),
        DefectPolicy::Warn => {
            eprintln!("warning: {summary}");
            Ok(shape)
        }
        DefectPolicy::Repair => {
            let report = shell_pca::defects::repair_relative_to(
                topology,
                &[mean],
                &mut shape,
                &options,
                REPAIR_ROUNDS,
            );
            eprintln!(
                "repaired: {}: {} vertices smoothed",
                path.display(),
                report.moved[0].len()
            );
            if let Some(left) = report.remaining.first() {
                eprintln!(
                    "warning: not repaired in {REPAIR_ROUNDS} rounds: {}: {} defects, worst: {left}",
                    path.display(),
                    report.remaining.len()
                );
            }
            Ok(shape)
        }
    }
}

/// Warns about defects of a computed `mean` relative to its inputs (a
/// triangle the elastic mean collapsed): they dominate the Hessian metric
/// of a Shell model built at it. Returns how many there are.
pub fn warn_mean_defects(set: &MeshSet, mean: &[f64], args: &DefectArgs) -> usize {
    let found = shell_pca::defects::defects_relative_to(
        &set.topology,
        &set.shape_slices(),
        mean,
        &args.options(),
    );
    if let Some(worst) = found.first() {
        eprintln!(
            "warning: the elastic mean has {} defect{} relative to its inputs, worst: {worst}; a Shell model's first modes will be dominated by {}",
            found.len(),
            if found.len() == 1 { "" } else { "s" },
            if found.len() == 1 { "it" } else { "them" }
        );
    }
    found.len()
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// A folder of meshes (natural order) or a list of mesh files.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    #[command(flatten)]
    thresholds: DefectThresholds,
    /// Defects listed per shape (worst first).
    #[arg(long, default_value_t = 5)]
    per_shape: usize,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// Exit status of `check` when it finds defects.
const DEFECTS_FOUND: u8 = 1;

fn defect_json(d: &Defect) -> serde_json::Value {
    match *d {
        Defect::CollapsedFace {
            face,
            vertices,
            area_ratio,
            ..
        } => serde_json::json!({
            "kind": "collapsed_face", "face": face, "vertices": vertices, "area_ratio": area_ratio,
        }),
        Defect::FoldedHinge {
            edge,
            vertices,
            angle,
            median_angle,
            ..
        } => serde_json::json!({
            "kind": "folded_hinge", "edge": edge, "vertices": vertices,
            "angle_degrees": angle.to_degrees(), "median_angle_degrees": median_angle.to_degrees(),
        }),
        Defect::CreasedByRepair {
            edge,
            vertices,
            angle,
            input_angle,
            ..
        } => serde_json::json!({
            "kind": "creased_by_repair", "edge": edge, "vertices": vertices,
            "angle_degrees": angle.to_degrees(), "input_angle_degrees": input_angle.to_degrees(),
        }),
    }
}

pub fn check(args: &CheckArgs) -> Result<ExitCode> {
    let set = crate::model::load_set(&args.inputs)?;
    let options = args.thresholds.options();
    let defects = find_defects(&set.topology, &set.shape_slices(), &options);
    let groups = by_shape(&defects);
    if args.json {
        let shapes: Vec<serde_json::Value> = groups
            .iter()
            .map(|(s, mine)| {
                let mine: Vec<serde_json::Value> = mine.iter().map(|d| defect_json(d)).collect();
                serde_json::json!({ "file": set.paths[*s], "index": s, "defects": mine })
            })
            .collect();
        let v = serde_json::json!({
            "shapes": set.len(),
            "vertices": set.vertex_count(),
            "faces": set.faces.len(),
            "defective_shapes": shapes,
            "collapse_ratio": options.area_ratio,
            "fold_degrees": args.thresholds.fold_degrees,
        });
        println!("{v}");
    } else {
        println!(
            "{} shapes, {} vertices, {} faces; collapsed: area share < {} of the face's median, folded: |dihedral| > {}° and > 90° from its median",
            set.len(),
            set.vertex_count(),
            set.faces.len(),
            options.area_ratio,
            args.thresholds.fold_degrees
        );
        for (s, mine) in &groups {
            println!("{}: {} defects", set.paths[*s].display(), mine.len());
            for d in mine.iter().take(args.per_shape) {
                println!("  {d}");
            }
        }
        if groups.is_empty() {
            println!("no defects");
        } else {
            println!(
                "{} of {} shapes have defects; `--defects exclude` leaves them out of mean, build and eval",
                groups.len(),
                set.len()
            );
        }
    }
    Ok(if groups.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(DEFECTS_FOUND)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_repair_widens_its_rings_by_default_only_for_a_paths_ends() {
        let args = |rings| DefectArgs {
            defects: Some(DefectPolicy::Repair),
            thresholds: DefectThresholds {
                repair_rings: rings,
                ..Default::default()
            },
        };
        let unset = args(None);
        assert_eq!(
            unset.options_for(SetUse::Path).rings,
            RepairRings::WidenWhenStuck
        );
        for usage in [SetUse::Shell, SetUse::Euclidean] {
            assert_eq!(unset.options_for(usage).rings, RepairRings::Fixed);
        }
        // A given flag wins for every use.
        let fixed = args(Some(RepairRingsArg::Fixed));
        assert_eq!(fixed.options_for(SetUse::Path).rings, RepairRings::Fixed);
        let widened = args(Some(RepairRingsArg::WidenWhenStuck));
        assert_eq!(
            widened.options_for(SetUse::Shell).rings,
            RepairRings::WidenWhenStuck
        );
    }
}

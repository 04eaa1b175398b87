//! The elements around a few vertices as a mesh of their own, for local
//! solves ([`crate::newton::LocalRelaxation`]).
//!
//! A [`VertexPatch`] of vertices `S` holds every face with a corner in
//! `S ∪ N(S)` (`N` the one-ring). That includes every face and hinge whose
//! energy depends on a vertex of `S`: a face at `v ∈ S` has its corners in
//! `S ∪ N(S)`, and the hinge on edge `(p, q)` of faces `(p, q, r)`,
//! `(q, p, s)` with `v ∈ {p, q, r, s}` has both faces in the patch (each
//! has a corner in `S ∪ N(S)`: `p`), so `(p, q)` is an interior edge of the
//! patch too. Every other element of the patch involves no vertex of `S`.
//! So, as a function of the positions of `S` alone, any energy on the patch
//! differs from the same energy on the whole mesh by a constant, and the
//! two have the same derivatives in `S`. And where only `S` moves, only
//! elements of the patch change: the whole energy changes by what the
//! patch energy does, and its gradient, at every vertex, by what the
//! patch energy's gradient does ([`VertexPatch::relax`]).

use shell_energy::{ShellEnergy, Topology, TopologyError};

use crate::newton::{LocalRelaxation, Objective, Relaxed, relax_dofs, stiff_vertices};

/// A few vertices of a mesh and the faces around them, with the energy of
/// the same material on that submesh.
#[derive(Debug, Clone)]
pub struct VertexPatch {
    /// The patch's vertices in the mesh (patch vertex `i` is mesh vertex
    /// `vertices[i]`); the relaxed vertices come first, in the order given.
    vertices: Vec<usize>,
    /// How many of them are the relaxed vertices.
    relaxed: usize,
    /// Vertices of the whole mesh.
    mesh_vertices: usize,
    energy: ShellEnergy,
}

impl VertexPatch {
    /// The patch of `relaxed` (distinct vertices of `energy`'s mesh) with
    /// `energy`'s material parameters.
    ///
    /// Errors: only for an empty or out-of-range `relaxed` (a submesh of a
    /// valid topology is valid).
    pub fn new(energy: &ShellEnergy, relaxed: &[usize]) -> Result<Self, TopologyError> {
        let topology = energy.topology();
        let n = topology.vertex_count();
        let faces = topology.faces();
        if let Some(&v) = relaxed.iter().find(|&&v| v >= n) {
            return Err(TopologyError::IndexOutOfRange {
                face: 0,
                vertex: v,
                vertex_count: n,
            });
        }
        let mut in_relaxed = vec![false; n];
        for &v in relaxed {
            in_relaxed[v] = true;
        }
        let mut near = in_relaxed.clone();
        for f in faces {
            if f.iter().any(|&v| in_relaxed[v as usize]) {
                for &v in f {
                    near[v as usize] = true;
                }
            }
        }
        let mut local = vec![usize::MAX; n];
        let mut vertices = Vec::new();
        for &v in relaxed {
            if local[v] == usize::MAX {
                local[v] = vertices.len();
                vertices.push(v);
            }
        }
        let relaxed_count = vertices.len();
        let mut patch_faces = Vec::new();
        for f in faces {
            if f.iter().any(|&v| near[v as usize]) {
                patch_faces.push(f.map(|v| {
                    let v = v as usize;
                    if local[v] == usize::MAX {
                        local[v] = vertices.len();
                        vertices.push(v);
                    }
                    local[v]
                }));
            }
        }
        let topology = Topology::new(vertices.len(), &patch_faces)?;
        Ok(Self {
            vertices,
            relaxed: relaxed_count,
            mesh_vertices: n,
            energy: ShellEnergy::new(topology, *energy.params()),
        })
    }

    /// The patch of the vertices worth relaxing at `gradient` (a field of
    /// `energy`'s vertices, possibly several shapes stacked;
    /// [`stiff_vertices`]), or `None` when none are.
    pub fn of_stiff_vertices(
        energy: &ShellEnergy,
        gradient: &[f64],
        options: &LocalRelaxation,
    ) -> Option<Self> {
        let vertices = stiff_vertices(gradient, energy.topology().vertex_count(), options)?;
        Self::new(energy, &vertices).ok()
    }

    /// The energy on the patch.
    pub fn energy(&self) -> &ShellEnergy {
        &self.energy
    }

    /// The patch's part of `positions` (a mesh shape, `3n` entries).
    pub fn restrict(&self, positions: &[f64]) -> Vec<f64> {
        self.vertices
            .iter()
            .flat_map(|&v| [positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]])
            .collect()
    }

    /// The DOFs of the relaxed vertices in `blocks` patch shapes stacked,
    /// leaving out those whose mesh DOF (in the mesh shapes stacked the
    /// same way) is in `fixed`.
    pub fn relaxed_dofs(&self, blocks: usize, fixed: &[usize]) -> Vec<usize> {
        let (patch_dofs, mesh_dofs) = (3 * self.vertices.len(), 3 * self.mesh_vertices);
        let mut dofs = Vec::with_capacity(3 * blocks * self.relaxed);
        for b in 0..blocks {
            for (i, &v) in self.vertices[..self.relaxed].iter().enumerate() {
                for j in 0..3 {
                    if !fixed.contains(&(b * mesh_dofs + 3 * v + j)) {
                        dofs.push(b * patch_dofs + 3 * i + j);
                    }
                }
            }
        }
        dofs
    }

    /// Relaxes the relaxed vertices of `local` (`blocks` patch shapes
    /// stacked, `objective`'s unknowns on the patch: the same sum of
    /// element energies as the whole objective's, on the patch) by
    /// [`relax_dofs`], leaving out the DOFs whose mesh DOF is in `fixed`,
    /// and writes them into `x` (the mesh shapes stacked the same way).
    ///
    /// Where a step was taken, `gradient` (the whole objective's at `x`, the
    /// same stacking) is brought up to date at every patch vertex by the
    /// change in `objective`'s gradient, and the change in `objective`'s
    /// value is returned as the whole objective's ([`Relaxed::Updated`]; see
    /// the module docs). Otherwise `x` and `gradient` are unchanged
    /// ([`Relaxed::Unchanged`]).
    #[allow(clippy::too_many_arguments)]
    pub fn relax<O: Objective>(
        &self,
        objective: &O,
        local: &mut [f64],
        blocks: usize,
        fixed: &[usize],
        options: &LocalRelaxation,
        x: &mut [f64],
        gradient: &mut [f64],
    ) -> Result<Relaxed, O::Error> {
        let dofs = self.relaxed_dofs(blocks, fixed);
        let before = objective.value(local)?;
        let mut change = vec![0.0; local.len()];
        objective.gradient(local, &mut change)?;
        if relax_dofs(objective, local, &dofs, options)? == 0 {
            return Ok(Relaxed::Unchanged);
        }
        let after = objective.value(local)?;
        let mut relaxed_gradient = vec![0.0; local.len()];
        objective.gradient(local, &mut relaxed_gradient)?;
        for (c, g) in change.iter_mut().zip(&relaxed_gradient) {
            *c = g - *c;
        }
        self.write_relaxed(local, blocks, x);
        let (patch_dofs, mesh_dofs) = (3 * self.vertices.len(), 3 * self.mesh_vertices);
        for b in 0..blocks {
            for (i, &v) in self.vertices.iter().enumerate() {
                let (p, m) = (b * patch_dofs + 3 * i, b * mesh_dofs + 3 * v);
                for j in 0..3 {
                    gradient[m + j] += change[p + j];
                }
            }
        }
        Ok(Relaxed::Updated {
            value_change: after - before,
        })
    }

    /// Writes the relaxed vertices of `blocks` patch shapes stacked
    /// (`local`) into the mesh shapes stacked the same way (`x`).
    pub fn write_relaxed(&self, local: &[f64], blocks: usize, x: &mut [f64]) {
        let (patch_dofs, mesh_dofs) = (3 * self.vertices.len(), 3 * self.mesh_vertices);
        for b in 0..blocks {
            for (i, &v) in self.vertices[..self.relaxed].iter().enumerate() {
                let (p, m) = (b * patch_dofs + 3 * i, b * mesh_dofs + 3 * v);
                x[m..m + 3].copy_from_slice(&local[p..p + 3]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};
    use shell_energy::{ShellEnergy, ShellParams, Topology};

    use super::VertexPatch;
    use crate::newton::{LocalRelaxation, Objective, Relaxed};
    use crate::synthetic::{cylinder, grid, icosphere};
    use crate::test_util::max_abs_diff;

    fn jitter(x: &[f64], scale: f64, rng: &mut StdRng) -> Vec<f64> {
        x.iter()
            .map(|v| v + scale * (rng.random::<f64>() - 0.5))
            .collect()
    }

    /// On a closed sphere, an open cylinder and a flat grid (boundary
    /// vertices relaxed too), the patch energy's derivatives in the relaxed
    /// vertices equal the whole mesh's, and moving only those vertices
    /// changes both energies by the same amount.
    #[test]
    fn the_patch_energy_differs_from_the_mesh_energy_by_a_constant() {
        let mut rng = StdRng::seed_from_u64(7);
        for (name, (x, faces), relaxed) in [
            ("sphere", icosphere(2), vec![0, 17, 40, 41]),
            ("cylinder", cylinder(12, 6, 0.5, 2.0), vec![0, 1, 30, 71]),
            ("grid", grid(6, 5, 1.0, 1.0), vec![0, 8, 9, 29]),
        ] {
            let n = x.len() / 3;
            let energy = ShellEnergy::new(
                Topology::new(n, &faces).unwrap(),
                ShellParams::for_shape(&x),
            );
            let size = shell_energy::geometry::bounding_box_diagonal(&x);
            let reference = jitter(&x, 0.02 * size, &mut rng);
            let deformed = jitter(&x, 0.1 * size, &mut rng);
            let patch = VertexPatch::new(&energy, &relaxed).unwrap();
            let (pr, pd) = (patch.restrict(&reference), patch.restrict(&deformed));
            assert!(patch.energy().topology().vertex_count() < n, "{name}");

            let (mut g, mut pg) = (vec![0.0; 3 * n], vec![0.0; pd.len()]);
            energy
                .gradient_deformed(&reference, &deformed, &mut g)
                .unwrap();
            patch.energy().gradient_deformed(&pr, &pd, &mut pg).unwrap();
            let (mut gr, mut pgr) = (vec![0.0; 3 * n], vec![0.0; pd.len()]);
            energy
                .gradient_reference(&reference, &deformed, &mut gr)
                .unwrap();
            patch
                .energy()
                .gradient_reference(&pr, &pd, &mut pgr)
                .unwrap();
            let scale = g.iter().chain(&gr).fold(0.0f64, |m, v| m.max(v.abs()));
            for (i, &v) in relaxed.iter().enumerate() {
                for j in 0..3 {
                    let (a, b) = (g[3 * v + j], pg[3 * i + j]);
                    assert!(
                        (a - b).abs() <= 1e-12 * scale,
                        "{name} vertex {v}: {a} vs {b}"
                    );
                    let (a, b) = (gr[3 * v + j], pgr[3 * i + j]);
                    assert!(
                        (a - b).abs() <= 1e-12 * scale,
                        "{name} vertex {v}: {a} vs {b}"
                    );
                }
            }
            // A move of the relaxed vertices only, written back through the patch.
            let mut moved_local = pd.clone();
            for p in patch.relaxed_dofs(1, &[]) {
                moved_local[p] += 0.05 * size * (rng.random::<f64>() - 0.5);
            }
            let mut moved = deformed.clone();
            patch.write_relaxed(&moved_local, 1, &mut moved);
            let changed = (0..n).filter(|&v| moved[3 * v..3 * v + 3] != deformed[3 * v..3 * v + 3]);
            assert!(changed.clone().all(|v| relaxed.contains(&v)), "{name}");
            assert_eq!(changed.count(), relaxed.len(), "{name}");
            let full = |d: &[f64]| energy.energy(&reference, d).unwrap().total;
            let local = |d: &[f64]| patch.energy().energy(&pr, d).unwrap().total;
            let (df, dl) = (
                full(&moved) - full(&deformed),
                local(&moved_local) - local(&pd),
            );
            assert!(df.abs() > 0.0, "{name}");
            assert!(
                (df - dl).abs() <= 1e-10 * full(&deformed),
                "{name}: {df} vs {dl}"
            );
        }
    }

    /// Fixed mesh DOFs are left out of the relaxed DOFs, block by block.
    /// `x` with the DOFs of `vertices` in every one of the `blocks` stacked
    /// shapes pushed by up to `scale`.
    fn pushed(
        x: &[f64],
        blocks: usize,
        vertices: &[usize],
        scale: f64,
        rng: &mut StdRng,
    ) -> Vec<f64> {
        let d = x.len() / blocks;
        let mut y = x.to_vec();
        for b in 0..blocks {
            for &v in vertices {
                for j in 0..3 {
                    y[b * d + 3 * v + j] += scale * (rng.random::<f64>() - 0.5);
                }
            }
        }
        y
    }

    /// Relaxes `objective` at `x` (a few vertices pushed far, so that they
    /// carry the gradient) and checks the relaxation's value change and
    /// updated gradient against the whole objective evaluated afresh.
    fn check_relaxation_update<O: Objective>(name: &str, objective: &O, x: &[f64]) {
        let options = LocalRelaxation {
            max_vertices: 8,
            share: 0.5,
            ..LocalRelaxation::STIFF_VERTICES
        };
        let mut relaxed = x.to_vec();
        let mut gradient = vec![0.0; x.len()];
        objective.gradient(x, &mut gradient).unwrap();
        let before = objective.value(x).unwrap();
        let outcome = objective
            .relax(&mut relaxed, &mut gradient, &[], &options)
            .unwrap();
        let Relaxed::Updated { value_change } = outcome else {
            panic!("{name}: {outcome:?}");
        };
        let after = objective.value(&relaxed).unwrap();
        assert!(value_change < 0.0, "{name}: {value_change}");
        // The change is far above the round-off of the whole sums.
        assert!(
            -value_change > 1e-6 * before,
            "{name}: {value_change} of {before}"
        );
        assert!(
            ((after - before) - value_change).abs() <= 1e-12 * before,
            "{name}: {} vs {value_change}",
            after - before
        );
        let mut fresh = vec![0.0; x.len()];
        objective.gradient(&relaxed, &mut fresh).unwrap();
        let scale = fresh.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        let worst = max_abs_diff(&fresh, &gradient);
        assert!(worst <= 1e-10 * scale, "{name}: {worst:e} of {scale:e}");
        // The relaxation moved the gradient beyond the relaxed vertices
        // (their neighbours'), so the check above covers those too.
        let mut old = vec![0.0; x.len()];
        objective.gradient(x, &mut old).unwrap();
        let moved_vertices = (0..x.len() / 3)
            .filter(|&v| (0..3).any(|j| (old[3 * v + j] - fresh[3 * v + j]).abs() > 1e-6 * scale))
            .count();
        let relaxed_vertices = (0..x.len() / 3)
            .filter(|&v| relaxed[3 * v..3 * v + 3] != x[3 * v..3 * v + 3])
            .count();
        assert!(
            moved_vertices > relaxed_vertices,
            "{name}: {moved_vertices} vs {relaxed_vertices}"
        );
    }

    #[test]
    fn issue_4_a_relaxation_updates_the_whole_value_and_gradient_from_its_patch() {
        use crate::geodesic::path::GeodesicObjective;
        use crate::mean::MeanObjective;
        let mut rng = StdRng::seed_from_u64(11);
        for (name, (x, faces), stiff) in [
            ("sphere", icosphere(2), vec![3, 40]),
            ("cylinder", cylinder(12, 6, 0.5, 2.0), vec![30]),
            ("grid", grid(7, 6, 1.0, 1.0), vec![0, 20]),
        ] {
            let n = x.len() / 3;
            let energy = ShellEnergy::new(
                Topology::new(n, &faces).unwrap(),
                ShellParams::for_shape(&x),
            );
            let size = shell_energy::geometry::bounding_box_diagonal(&x);
            let end = jitter(&x, 0.05 * size, &mut rng);
            // A path of K = 3 (two interior shapes).
            let interior: Vec<f64> = [1.0 / 3.0, 2.0 / 3.0]
                .iter()
                .flat_map(|t| x.iter().zip(&end).map(move |(a, b)| a + t * (b - a)))
                .collect();
            let interior = pushed(&interior, 2, &stiff, 0.1 * size, &mut rng);
            let path = GeodesicObjective::new(&energy, &x, &end, 3);
            check_relaxation_update(&format!("{name} path"), &path, &interior);
            // An average of three shapes.
            let others = [
                jitter(&x, 0.005 * size, &mut rng),
                jitter(&x, 0.005 * size, &mut rng),
            ];
            let references: Vec<&[f64]> = [x.as_slice(), &others[0], &others[1]].to_vec();
            let weights = [0.5, 0.25, 0.25];
            let mean = MeanObjective::new(&energy, &references, Some(&weights));
            let start = pushed(
                &jitter(&x, 0.002 * size, &mut rng),
                1,
                &stiff,
                0.1 * size,
                &mut rng,
            );
            check_relaxation_update(&format!("{name} average"), &mean, &start);
        }
    }

    #[test]
    fn relaxed_dofs_skip_the_fixed_ones() {
        let (x, faces) = grid(4, 4, 1.0, 1.0);
        let n = x.len() / 3;
        let energy = ShellEnergy::new(
            Topology::new(n, &faces).unwrap(),
            ShellParams::for_shape(&x),
        );
        let patch = VertexPatch::new(&energy, &[5, 6]).unwrap();
        let m = patch.energy().topology().vertex_count();
        // Vertex 6's x in block 0 and vertex 5's z in block 1 are fixed.
        let dofs = patch.relaxed_dofs(2, &[3 * 6, 3 * n + 3 * 5 + 2]);
        assert_eq!(
            dofs,
            vec![
                0,
                1,
                2,
                4,
                5,
                3 * m,
                3 * m + 1,
                3 * m + 3,
                3 * m + 4,
                3 * m + 5
            ]
        );
        assert!(VertexPatch::new(&energy, &[n]).is_err());
    }
}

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
//! two have the same derivatives in `S`.

use shell_energy::{ShellEnergy, Topology, TopologyError};

use crate::newton::{LocalRelaxation, Objective, relax_dofs, stiff_vertices};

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
    /// stacked, `objective`'s unknowns on the patch) by [`relax_dofs`],
    /// leaving out the DOFs whose mesh DOF is in `fixed`, and writes them
    /// into `x` (the mesh shapes stacked the same way). Returns whether any
    /// step was taken (`x` unchanged otherwise).
    pub fn relax<O: Objective>(
        &self,
        objective: &O,
        local: &mut [f64],
        blocks: usize,
        fixed: &[usize],
        options: &LocalRelaxation,
        x: &mut [f64],
    ) -> Result<bool, O::Error> {
        let dofs = self.relaxed_dofs(blocks, fixed);
        if relax_dofs(objective, local, &dofs, options)? == 0 {
            return Ok(false);
        }
        self.write_relaxed(local, blocks, x);
        Ok(true)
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
    use crate::synthetic::{cylinder, grid, icosphere};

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

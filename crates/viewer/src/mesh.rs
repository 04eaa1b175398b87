//! CPU side of drawing a shape: normals and the GPU vertex array.
//!
//! The surface is drawn as a triangle soup (three vertices per face) so a
//! per-face colour map needs no duplicated index logic and every corner can
//! carry barycentric coordinates for the wireframe overlay. Normals are
//! recomputed from the current positions on every change (area-weighted
//! vertex normals, so the surface is smooth-shaded). All buffers are kept
//! and reused: after the first frame, changing the shape allocates nothing.

use bytemuck::{Pod, Zeroable};

use crate::colour::{self, Field};

/// One corner of the triangle soup as the shader reads it.
///
/// Layout (48 bytes, all `f32`): `position` (location 0), `normal`
/// (location 1), `colour` (location 2, linear RGB in `[0, 1]`),
/// `barycentric` (location 3, a unit vector per corner).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuVertex {
    /// Position (model units).
    pub position: [f32; 3],
    /// Unit normal (zero on an isolated degenerate vertex).
    pub normal: [f32; 3],
    /// Surface colour.
    pub colour: [f32; 3],
    /// `(1,0,0)`, `(0,1,0)` or `(0,0,1)`.
    pub barycentric: [f32; 3],
}

/// The neutral surface colour when no field is shown (linear RGB).
pub const BASE_COLOUR: [f32; 3] = [0.48, 0.50, 0.56];

/// Reusable buffers that turn a shape into [`GpuVertex`]es.
#[derive(Debug, Default)]
pub struct SoupBuilder {
    normals: Vec<[f64; 3]>,
    colours: Vec<[f32; 3]>,
    /// The vertices of the last [`Self::build`].
    pub vertices: Vec<GpuVertex>,
}

impl SoupBuilder {
    /// Fills [`Self::vertices`] for `positions` (vertex-interleaved) and
    /// `faces`, coloured by `values` of `field` (per face or per vertex as
    /// the field says; empty = [`BASE_COLOUR`]) mapped by `[0, max]`.
    pub fn build(
        &mut self,
        positions: &[f64],
        faces: &[[usize; 3]],
        field: Field,
        values: &[f64],
        max: f64,
    ) {
        vertex_normals_into(positions, faces, &mut self.normals);
        let inv = if max > 0.0 { 1.0 / max } else { 0.0 };
        let coloured = field != Field::None && !values.is_empty();
        // One ramp lookup per element (face or vertex), not per corner.
        self.colours.clear();
        if coloured {
            self.colours
                .extend(values.iter().map(|v| colour::linear(colour::ramp(v * inv))));
        }
        self.vertices.clear();
        for (fi, f) in faces.iter().enumerate() {
            for (c, &v) in f.iter().enumerate() {
                let mut bary = [0.0; 3];
                bary[c] = 1.0;
                let colour = if !coloured {
                    BASE_COLOUR
                } else if field.per_face() {
                    self.colours[fi]
                } else {
                    self.colours[v]
                };
                let n = self.normals[v];
                self.vertices.push(GpuVertex {
                    position: [
                        positions[3 * v] as f32,
                        positions[3 * v + 1] as f32,
                        positions[3 * v + 2] as f32,
                    ],
                    normal: [n[0] as f32, n[1] as f32, n[2] as f32],
                    colour,
                    barycentric: bary,
                });
            }
        }
    }
}

/// Area-weighted unit vertex normals `n_i ∝ Σ_{T ∋ i} (x_1 − x_0) × (x_2 − x_0)`
/// (counter-clockwise faces point outwards), into `out` (resized to `n`).
/// A vertex whose face normals cancel gets the zero vector.
pub fn vertex_normals_into(positions: &[f64], faces: &[[usize; 3]], out: &mut Vec<[f64; 3]>) {
    let n = positions.len() / 3;
    out.clear();
    out.resize(n, [0.0; 3]);
    let p = |i: usize| [positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]];
    for f in faces {
        let (a, b, c) = (p(f[0]), p(f[1]), p(f[2]));
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let w = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        for &i in f {
            for d in 0..3 {
                out[i][d] += w[d];
            }
        }
    }
    for nrm in out.iter_mut() {
        let len = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt();
        if len > 0.0 {
            for d in nrm.iter_mut() {
                *d /= len;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A regular tetrahedron with outward (counter-clockwise) faces.
    fn tetrahedron() -> (Vec<f64>, Vec<[usize; 3]>) {
        let p = vec![
            1.0, 1.0, 1.0, -1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0, -1.0,
        ];
        let f = vec![[0, 1, 3], [0, 2, 1], [0, 3, 2], [1, 2, 3]];
        (p, f)
    }

    #[test]
    fn tetrahedron_normals_point_outwards() {
        let (p, f) = tetrahedron();
        let mut n = Vec::new();
        vertex_normals_into(&p, &f, &mut n);
        for (i, nrm) in n.iter().enumerate() {
            let x = &p[3 * i..3 * i + 3];
            let len = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
            let cos = (nrm[0] * x[0] + nrm[1] * x[1] + nrm[2] * x[2]) / len;
            assert!((cos - 1.0).abs() < 1e-12, "vertex {i}: {nrm:?}");
        }
    }

    #[test]
    fn soup_has_three_corners_per_face_and_reuses_its_buffer() {
        let (p, f) = tetrahedron();
        let mut b = SoupBuilder::default();
        b.build(&p, &f, Field::Membrane, &[0.0, 1.0, 2.0, 4.0], 4.0);
        assert_eq!(b.vertices.len(), 12);
        assert_eq!(b.vertices[9].colour, colour::linear(colour::ramp(1.0)));
        assert_eq!(b.vertices[0].colour, colour::linear(colour::ramp(0.0)));
        assert_eq!(b.vertices[4].barycentric, [0.0, 1.0, 0.0]);
        let ptr = b.vertices.as_ptr();
        b.build(&p, &f, Field::None, &[], 0.0);
        assert_eq!(ptr, b.vertices.as_ptr(), "rebuilding reallocated");
        assert!(b.vertices.iter().all(|v| v.colour == BASE_COLOUR));
    }
}

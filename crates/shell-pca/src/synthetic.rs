//! Small meshes made by code: for tests, examples and the embedded demo.
//! Each returns positions (interleaved) and consistently oriented triangles.

use std::collections::HashMap;

/// Positions and triangles.
pub type MeshData = (Vec<f64>, Vec<[usize; 3]>);

/// A unit icosphere (closed, genus 0): the icosahedron with each face split
/// into 4 `subdivisions` times, projected to the sphere.
/// `10·4^s + 2` vertices.
pub fn icosphere(subdivisions: usize) -> MeshData {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut pts: Vec<[f64; 3]> = vec![
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    let mut faces: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut mid: HashMap<(usize, usize), usize> = HashMap::new();
        let mut next = Vec::with_capacity(faces.len() * 4);
        let mut midpoint = |a: usize, b: usize, pts: &mut Vec<[f64; 3]>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let (p, q) = (pts[a], pts[b]);
                pts.push([
                    (p[0] + q[0]) / 2.0,
                    (p[1] + q[1]) / 2.0,
                    (p[2] + q[2]) / 2.0,
                ]);
                pts.len() - 1
            })
        };
        for &[a, b, c] in &faces {
            let ab = midpoint(a, b, &mut pts);
            let bc = midpoint(b, c, &mut pts);
            let ca = midpoint(c, a, &mut pts);
            next.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        faces = next;
    }
    let positions = pts
        .iter()
        .flat_map(|p| {
            let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            [p[0] / r, p[1] / r, p[2] / r]
        })
        .collect();
    (positions, faces)
}

/// A flat `width x height` rectangle in the `z = 0` plane split into
/// `nx x ny` cells, two triangles each, diagonals alternating (one boundary
/// loop).
pub fn grid(nx: usize, ny: usize, width: f64, height: f64) -> MeshData {
    let mut positions = Vec::with_capacity(3 * (nx + 1) * (ny + 1));
    for j in 0..=ny {
        for i in 0..=nx {
            positions.extend_from_slice(&[
                width * i as f64 / nx as f64,
                height * j as f64 / ny as f64,
                0.0,
            ]);
        }
    }
    let id = |i: usize, j: usize| j * (nx + 1) + i;
    let mut faces = Vec::with_capacity(2 * nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if (i + j) % 2 == 0 {
                faces.push([a, b, c]);
                faces.push([a, c, d]);
            } else {
                faces.push([a, b, d]);
                faces.push([b, c, d]);
            }
        }
    }
    (positions, faces)
}

/// An open cylinder of the given radius and length along `z`, `around`
/// vertices per ring and `along` segments (two boundary loops).
pub fn cylinder(around: usize, along: usize, radius: f64, length: f64) -> MeshData {
    let mut positions = Vec::with_capacity(3 * around * (along + 1));
    for j in 0..=along {
        for i in 0..around {
            // Alternate rings are rotated half a step: better-shaped triangles.
            let phi = std::f64::consts::TAU * (i as f64 + 0.5 * (j % 2) as f64) / around as f64;
            positions.extend_from_slice(&[
                radius * phi.cos(),
                radius * phi.sin(),
                length * j as f64 / along as f64,
            ]);
        }
    }
    let id = |i: usize, j: usize| j * around + (i % around);
    let mut faces = Vec::with_capacity(2 * around * along);
    for j in 0..along {
        for i in 0..around {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if j % 2 == 0 {
                faces.push([a, b, d]);
                faces.push([b, c, d]);
            } else {
                faces.push([a, b, c]);
                faces.push([a, c, d]);
            }
        }
    }
    (positions, faces)
}

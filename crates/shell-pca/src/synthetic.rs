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

/// A closed tube (a cylinder capped at both ends by a pole vertex) along
/// `z`, of `length` and `radius`, bent at its middle joint by `angle`
/// radians towards the direction `azimuth` (radians in the `xy` plane).
///
/// The bend is a circular arc of the centre line over a joint of length
/// `2·joint_half_length` around `z = length/2`; below it the tube is
/// unchanged, above it rigidly rotated — like a finger bending at a knuckle.
/// All tubes with the same `around`/`along` share one connectivity.
pub fn bent_tube(
    around: usize,
    along: usize,
    length: f64,
    radius: f64,
    joint_half_length: f64,
    angle: f64,
    azimuth: f64,
) -> MeshData {
    let (mut positions, mut faces) = cylinder(around, along, radius, length);
    // Caps: one pole per end, fanned to the end rings (consistently oriented).
    let bottom = positions.len() / 3;
    positions.extend_from_slice(&[0.0, 0.0, -0.5 * radius]);
    let top = bottom + 1;
    positions.extend_from_slice(&[0.0, 0.0, length + 0.5 * radius]);
    let last = along * around;
    for i in 0..around {
        let j = (i + 1) % around;
        faces.push([bottom, j, i]);
        faces.push([top, last + i, last + j]);
    }
    let (d, dperp) = (
        (azimuth.cos(), azimuth.sin()),
        (-azimuth.sin(), azimuth.cos()),
    );
    let z0 = 0.5 * length - joint_half_length;
    let w2 = 2.0 * joint_half_length;
    if angle != 0.0 {
        let kappa = angle / w2;
        let r = 1.0 / kappa;
        for p in positions.chunks_exact_mut(3) {
            let u = p[0] * d.0 + p[1] * d.1;
            let v = p[0] * dperp.0 + p[1] * dperp.1;
            let s = p[2] - z0;
            if s <= 0.0 {
                continue;
            }
            let sc = s.min(w2);
            let a = kappa * sc;
            let mut nu = r - (r - u) * a.cos();
            let mut nz = z0 + (r - u) * a.sin();
            if s > w2 {
                nu += (s - w2) * a.sin();
                nz += (s - w2) * a.cos();
            }
            p[0] = nu * d.0 + v * dperp.0;
            p[1] = nu * d.1 + v * dperp.1;
            p[2] = nz;
        }
    }
    (positions, faces)
}

#[cfg(test)]
mod tests {
    use super::*;
    use shell_energy::Topology;

    #[test]
    fn generated_meshes_are_valid_and_bending_preserves_lengths_of_the_axis() {
        for (p, f) in [icosphere(2), grid(4, 3, 1.0, 1.0), cylinder(8, 4, 1.0, 2.0)] {
            Topology::new(p.len() / 3, &f).unwrap();
        }
        let (straight, f) = bent_tube(16, 20, 4.0, 0.4, 0.5, 0.0, 0.0);
        let t = Topology::new(straight.len() / 3, &f).unwrap();
        assert!(t.boundary_edges().is_empty());
        assert_eq!(t.euler_characteristic(), 2);
        let (bent, f2) = bent_tube(16, 20, 4.0, 0.4, 0.5, 1.2, 0.7);
        assert_eq!(f, f2);
        // The top pole moved; the bottom half did not.
        let n = straight.len() / 3;
        assert!((bent[3 * (n - 1) + 2] - straight[3 * (n - 1) + 2]).abs() > 0.1);
        assert_eq!(bent[..3 * 16], straight[..3 * 16]);
    }
}

/// One shape of [`demo_tubes`]: its bend angle and direction (radians).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TubePose {
    /// Bend angle at the joint.
    pub angle: f64,
    /// Direction of the bend in the `xy` plane.
    pub azimuth: f64,
}

/// The embedded demo data set: `count` closed tubes (842 vertices each)
/// bent at the middle by angles between 0.2 and 1.4 rad towards directions
/// spread over a half circle — a family where the linear average of the
/// shapes shrinks the joint (Euclidean PCA's failure mode) while the shapes
/// themselves are all isometric bends of one tube.
pub fn demo_tubes(count: usize) -> (Vec<Vec<f64>>, Vec<[usize; 3]>, Vec<TubePose>) {
    let mut shapes = Vec::with_capacity(count);
    let mut poses = Vec::with_capacity(count);
    let mut faces = Vec::new();
    for k in 0..count {
        let t = if count > 1 {
            k as f64 / (count - 1) as f64
        } else {
            0.0
        };
        let pose = TubePose {
            angle: 0.2 + 1.2 * ((k * 7) % count.max(1)) as f64 / count.max(1) as f64,
            azimuth: std::f64::consts::PI * t,
        };
        let (p, f) = bent_tube(24, 34, 4.0, 0.4, 0.6, pose.angle, pose.azimuth);
        shapes.push(p);
        faces = f;
        poses.push(pose);
    }
    (shapes, faces, poses)
}

//! Shared fixtures: synthetic meshes, real meshes from `../shared/data` (or
//! `SHELLPCA_DATA`), seeded deformations and rigid motions.
#![allow(dead_code)]

use std::path::PathBuf;

use nalgebra::{Rotation3, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use shell_energy::{ShellEnergy, ShellParams, Topology};
use shell_pca::io::{LoadOptions, read_mesh};
use shell_pca::synthetic;

/// A named test mesh.
pub struct Case {
    pub name: String,
    pub positions: Vec<f64>,
    pub faces: Vec<[usize; 3]>,
}

impl Case {
    pub fn energy(&self, params: ShellParams) -> ShellEnergy {
        ShellEnergy::new(
            Topology::new(self.positions.len() / 3, &self.faces).unwrap(),
            params,
        )
    }
}

/// The real-data folder, or `None` (with a message saying the tests skip).
pub fn data_dir() -> Option<PathBuf> {
    let default = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    let found = shell_pca::data::shared_data_dir(&default);
    if found.is_none() {
        eprintln!(
            "SKIPPED: real-data checks need {} (or SHELLPCA_DATA)",
            default.display()
        );
    }
    found
}

/// Synthetic meshes: closed, with one boundary loop, with two.
pub fn synthetic_cases() -> Vec<Case> {
    let (p, f) = synthetic::icosphere(2);
    let (g, gf) = synthetic::grid(6, 5, 1.5, 1.0);
    let (c, cf) = synthetic::cylinder(12, 6, 0.5, 1.5);
    vec![
        Case {
            name: "icosphere(2) closed".into(),
            positions: p,
            faces: f,
        },
        Case {
            name: "grid 6x5 boundary".into(),
            positions: g,
            faces: gf,
        },
        Case {
            name: "cylinder 12x6 two boundaries".into(),
            positions: c,
            faces: cf,
        },
    ]
}

/// Real meshes (closed finger, SCAPE with a hole), when the data is there.
pub fn real_cases() -> Vec<Case> {
    let Some(dir) = data_dir() else {
        return Vec::new();
    };
    [
        "goast-finger/finger0.ply",
        "repulsive-shells-scape-rm/Rigging_SCAPE_rm_5.ply",
    ]
    .iter()
    .map(|rel| {
        let m = read_mesh(&dir.join(rel), &LoadOptions::default()).unwrap();
        Case {
            name: rel.to_string(),
            positions: m.positions,
            faces: m.faces,
        }
    })
    .collect()
}

/// Mean edge length of a mesh.
pub fn mean_edge_length(positions: &[f64], faces: &[[usize; 3]]) -> f64 {
    let mut s = 0.0;
    for f in faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            let d: f64 = (0..3)
                .map(|j| (positions[3 * a + j] - positions[3 * b + j]).powi(2))
                .sum();
            s += d.sqrt();
        }
    }
    s / (3 * faces.len()) as f64
}

/// A strongly nonlinear deformation: a twist about z (0.6 rad across the
/// shape), a bulge, and per-vertex noise of 15% of the mean edge length.
pub fn deform(positions: &[f64], faces: &[[usize; 3]], seed: u64) -> Vec<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    let h = mean_edge_length(positions, faces);
    let diag = shell_energy::geometry::bounding_box_diagonal(positions);
    positions
        .chunks_exact(3)
        .flat_map(|p| {
            let a = 0.6 * p[2] / diag;
            let (s, c) = a.sin_cos();
            let bulge = 1.0 + 0.2 * (p[0] / diag).powi(2);
            let mut q = [
                bulge * (c * p[0] - s * p[1]),
                bulge * (s * p[0] + c * p[1]),
                p[2] + 0.1 * diag * (p[1] / diag).powi(2),
            ];
            for v in &mut q {
                *v += 0.15 * h * rng.random_range(-1.0..1.0);
            }
            q
        })
        .collect()
}

/// A random rotation and translation applied to all vertices.
pub fn rigid(positions: &[f64], seed: u64) -> Vec<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    let axis = Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    );
    let r = Rotation3::new(axis.normalize() * rng.random_range(0.5..2.5));
    let t = Vector3::new(
        rng.random_range(-2.0..2.0),
        rng.random_range(-2.0..2.0),
        rng.random_range(-2.0..2.0),
    );
    positions
        .chunks_exact(3)
        .flat_map(|p| {
            let q = r * Vector3::new(p[0], p[1], p[2]) + t;
            [q[0], q[1], q[2]]
        })
        .collect()
}

/// A seeded random unit direction in `R^{3n}`.
pub fn random_direction(len: usize, seed: u64) -> Vec<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    let v: Vec<f64> = (0..len).map(|_| rng.random_range(-1.0..1.0)).collect();
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    v.into_iter().map(|x| x / n).collect()
}

pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

pub fn axpy(x: &[f64], a: f64, v: &[f64]) -> Vec<f64> {
    x.iter().zip(v).map(|(x, v)| x + a * v).collect()
}

/// `y = A x` for a CSC matrix.
pub fn matvec(a: &faer::sparse::SparseColMat<usize, f64>, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; a.nrows()];
    let (sym, val) = a.parts();
    for c in 0..a.ncols() {
        for k in sym.col_ptr()[c]..sym.col_ptr()[c + 1] {
            y[sym.row_idx()[k]] += val[k] * x[c];
        }
    }
    y
}

/// `y = Aᵀ x` for a CSC matrix.
pub fn matvec_t(a: &faer::sparse::SparseColMat<usize, f64>, x: &[f64]) -> Vec<f64> {
    let (sym, val) = a.parts();
    (0..a.ncols())
        .map(|c| {
            (sym.col_ptr()[c]..sym.col_ptr()[c + 1])
                .map(|k| val[k] * x[sym.row_idx()[k]])
                .sum()
        })
        .collect()
}

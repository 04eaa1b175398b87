//! The standard evaluations of a shape model (paper §6): compactness,
//! generalisation (leave one out) and specificity, each as a function of
//! the number of modes `K`, in two error measures: the mean vertex-to-vertex
//! distance after rigid alignment (length units) and the elastic energy
//! `W[truth, result]`.

use shell_energy::ShellEnergy;

use super::synth::{Synthesis, Units};
use super::{BuildOptions, ModelError, ShapeModel, build_model};
use crate::align::align_to;
use crate::mean::MeanInit;

/// Mean distance between corresponding vertices of `a` (rigidly aligned to
/// `b`) and `b`.
pub fn mean_vertex_distance(a: &[f64], b: &[f64]) -> f64 {
    let a = align_to(a, b);
    let n = (a.len() / 3).max(1) as f64;
    a.chunks_exact(3)
        .zip(b.chunks_exact(3))
        .map(|(p, q)| {
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
        })
        .sum::<f64>()
        / n
}

/// An error measured for `K = 1, 2, …` modes.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ErrorCurve {
    /// Number of modes `K` of each entry.
    pub modes: Vec<usize>,
    /// Mean vertex-to-vertex distance after rigid alignment.
    pub vertex_distance: Vec<f64>,
    /// Mean elastic energy `W[truth, result]`.
    pub energy: Vec<f64>,
}

/// Leave-one-out generalisation: for every shape, a model of the others
/// (kind and material of `options`; a Shell mean warm-started at `warm`),
/// the left-out shape projected on its first `K` modes and reconstructed by
/// `synthesis`; errors averaged over the shapes. `progress(i)` after each
/// fold.
pub fn generalisation(
    shapes: &[&[f64]],
    faces: &[[usize; 3]],
    options: &BuildOptions,
    warm: Option<&[f64]>,
    synthesis: &Synthesis,
    max_modes: usize,
    mut progress: impl FnMut(usize),
) -> Result<ErrorCurve, ModelError> {
    let m = shapes.len();
    if m < 3 {
        return Err(ModelError::TooFewShapes(m));
    }
    let kmax = max_modes.min(m - 1).max(1);
    let mut curve = ErrorCurve {
        modes: (1..=kmax).collect(),
        vertex_distance: vec![0.0; kmax],
        energy: vec![0.0; kmax],
    };
    let mut fold_options = options.clone();
    if let Some(w) = warm {
        fold_options.mean.init = MeanInit::Given(w.to_vec());
    }
    for i in 0..m {
        let others: Vec<&[f64]> = (0..m).filter(|&j| j != i).map(|j| shapes[j]).collect();
        let model = build_model(&others, faces, &fold_options, |_| {})?;
        let energy = model.energy()?;
        let metric = model.metric(&energy)?;
        for k in 1..=kmax {
            let p = model.project(&metric, shapes[i], k)?;
            let rec = model.shape_of(&energy, &p.tangent, synthesis)?;
            curve.vertex_distance[k - 1] += mean_vertex_distance(&rec, shapes[i]) / m as f64;
            curve.energy[k - 1] += energy.energy(&p.aligned, &rec)?.total / m as f64;
        }
        progress(i);
    }
    Ok(curve)
}

/// Specificity: `samples` shapes drawn from the model with its first `K`
/// modes (`N(0, λ_k/m)`, seeded), each compared with its nearest training
/// shape in vertex distance; the energy is `W[nearest, sample]`. Errors
/// averaged over the samples. `progress(K)` after each `K`.
pub fn specificity(
    model: &ShapeModel,
    energy: &ShellEnergy,
    training: &[&[f64]],
    samples: usize,
    seed: u64,
    synthesis: &Synthesis,
    max_modes: usize,
    mut progress: impl FnMut(usize),
) -> Result<ErrorCurve, ModelError> {
    let kmax = max_modes.min(model.mode_count()).max(1);
    let mut curve = ErrorCurve {
        modes: (1..=kmax).collect(),
        vertex_distance: vec![0.0; kmax],
        energy: vec![0.0; kmax],
    };
    let draws = model.sample_coefficients(samples, seed);
    for k in 1..=kmax {
        for c in &draws {
            let x = model.synthesize(energy, &c[..k], Units::Raw, synthesis)?;
            let (best, d) = training
                .iter()
                .enumerate()
                .map(|(i, t)| (i, mean_vertex_distance(&x, t)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((0, f64::INFINITY));
            curve.vertex_distance[k - 1] += d / samples as f64;
            let aligned = align_to(training[best], &x);
            curve.energy[k - 1] += energy.energy(&aligned, &x)?.total / samples as f64;
        }
        progress(k);
    }
    Ok(curve)
}

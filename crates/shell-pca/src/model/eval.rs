//! The standard evaluations of a shape model (paper §6): compactness,
//! generalisation (leave one out) and specificity, each as a function of
//! the number of modes `K`, in two error measures: the mean vertex-to-vertex
//! distance after rigid alignment (length units) and the elastic energy
//! `W[truth, result]`.

use nalgebra::Vector3;
use shell_energy::ShellEnergy;

use super::synth::{Synthesis, Units};
use super::{BuildOptions, ModelError, ShapeModel, build_model};
use crate::align::{align_to, rigid_alignment};
use crate::mean::MeanInit;

/// Mean distance between corresponding vertices of `a` (rigidly aligned to
/// `b`) and `b` (no allocation).
pub fn mean_vertex_distance(a: &[f64], b: &[f64]) -> f64 {
    let m = rigid_alignment(a, b);
    let n = (a.len() / 3).max(1) as f64;
    a.chunks_exact(3)
        .zip(b.chunks_exact(3))
        .map(|(p, q)| {
            let p = m.rotation * Vector3::new(p[0], p[1], p[2]) + m.translation;
            (p - Vector3::new(q[0], q[1], q[2])).norm()
        })
        .sum::<f64>()
        / n
}

/// The errors of one leave-one-out fold, for `K = 1 … kmax`.
#[derive(Debug, Clone, PartialEq)]
pub struct FoldErrors {
    /// Mean vertex distance per `K`.
    pub vertex_distance: Vec<f64>,
    /// `W[truth, reconstruction]` per `K`.
    pub energy: Vec<f64>,
}

/// Runs `f(i)` for `i in 0..count` on up to `available_parallelism` threads
/// (one thread on wasm32), returning the results in order.
fn parallel_map<T: Send>(count: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let threads = if cfg!(target_arch = "wasm32") {
        1
    } else {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    }
    .min(count.max(1));
    if threads <= 1 {
        return (0..count).map(f).collect();
    }
    let chunk = count.div_ceil(threads);
    let f = &f;
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                scope.spawn(move || {
                    (t * chunk..((t + 1) * chunk).min(count))
                        .map(f)
                        .collect::<Vec<T>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    })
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
/// `synthesis`; errors averaged over the shapes. Folds for which `cached(i)`
/// returns errors are not recomputed (resuming an interrupted run);
/// `fold_done(i, errors)` is called after each fold computed.
#[allow(clippy::too_many_arguments)]
pub fn generalisation(
    shapes: &[&[f64]],
    faces: &[[usize; 3]],
    options: &BuildOptions,
    warm: Option<&[f64]>,
    synthesis: &Synthesis,
    max_modes: usize,
    cached: impl Fn(usize) -> Option<FoldErrors>,
    mut fold_done: impl FnMut(usize, &FoldErrors),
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
        let fold = match cached(i)
            .filter(|f| f.vertex_distance.len() == kmax && f.energy.len() == kmax)
        {
            Some(f) => f,
            None => {
                let others: Vec<&[f64]> = (0..m).filter(|&j| j != i).map(|j| shapes[j]).collect();
                let model = build_model(&others, faces, &fold_options, |_| {})?;
                let energy = model.energy()?;
                let metric = model.metric(&energy)?;
                let mut fold = FoldErrors {
                    vertex_distance: Vec::with_capacity(kmax),
                    energy: Vec::with_capacity(kmax),
                };
                // The held-out shape's tangent once (a logarithm is a
                // geodesic solve), projected onto 1 … kmax modes.
                let (aligned, u) = model.tangent_of(&energy, shapes[i])?;
                for k in 1..=kmax {
                    let p = model.project_tangent(&metric, aligned.clone(), &u, k)?;
                    let rec = model.shape_of(&energy, &p.tangent, synthesis)?;
                    fold.vertex_distance
                        .push(mean_vertex_distance(&rec, shapes[i]));
                    fold.energy.push(energy.energy(&p.aligned, &rec)?.total);
                }
                fold_done(i, &fold);
                fold
            }
        };
        for k in 0..kmax {
            curve.vertex_distance[k] += fold.vertex_distance[k] / m as f64;
            curve.energy[k] += fold.energy[k] / m as f64;
        }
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
        // Samples on all cores; sums in sample order (deterministic).
        let per_sample = parallel_map(draws.len(), |i| -> Result<(f64, f64), ModelError> {
            let x = model.synthesize(energy, &draws[i][..k], Units::Raw, synthesis)?;
            let (best, d) = training
                .iter()
                .enumerate()
                .map(|(i, t)| (i, mean_vertex_distance(&x, t)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((0, f64::INFINITY));
            let aligned = align_to(training[best], &x);
            Ok((d, energy.energy(&aligned, &x)?.total))
        });
        for r in per_sample {
            let (d, w) = r?;
            curve.vertex_distance[k - 1] += d / samples as f64;
            curve.energy[k - 1] += w / samples as f64;
        }
        progress(k);
    }
    Ok(curve)
}

//! Shoots mode 1 of a saved model by `F` Exp2 steps to `+S σ` and prints
//! every step's Newton history: `cargo run --release -p shell-pca --example
//! mode_shoot -- model.npz [S] [F]`.
use std::time::Instant;

use shell_pca::geodesic::{Exp2Options, discrete_exp};
use shell_pca::model::file::load_model;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let model = load_model(args[1].as_ref()).expect("model");
    let s: f64 = args.get(2).map_or(3.0, |a| a.parse().expect("S"));
    let f: usize = args.get(3).map_or(6, |a| a.parse().expect("F"));
    let energy = model.energy().expect("energy");
    let sigma = model.sigmas()[0];
    let v: Vec<f64> = model.modes[0].iter().map(|w| s * sigma * w).collect();
    let t = Instant::now();
    let mut last = Instant::now();
    let r = discrete_exp(
        &energy,
        &model.mean,
        &v,
        f,
        &Exp2Options::default(),
        |k, r| {
            println!(
                "step {k}: {} iterations ({} accelerated, {} chord, {} continuation), residual {:.2e} -> {:.2e}, force {:.2e}, {:.2} s",
                r.iterations,
                r.accelerated_steps,
                r.chord_steps,
                r.continuation_steps,
                r.initial_residual,
                r.residual,
                r.force,
                last.elapsed().as_secs_f64()
            );
            last = Instant::now();
        },
    );
    match r {
        Ok(p) => println!(
            "{} frames in {:.2} s",
            p.frames.len(),
            t.elapsed().as_secs_f64()
        ),
        Err(e) => {
            if let shell_pca::geodesic::GeodesicError::Exp2NotConverged { report, frames, .. } = &e
            {
                where_it_grew(&energy, frames);
                for h in report.history.iter().take(40) {
                    println!(
                        "  it {} load {:.3} residual {:.3e} step {:.2e}",
                        h.iteration, h.load, h.residual, h.step_size
                    );
                }
            }
            println!("{e} after {:.2} s", t.elapsed().as_secs_f64());
        }
    }
}

/// The faces and hinges whose energy grew most from the first segment
/// `W[y_0, y_1]` to the last one reached: where the shot path blows up.
fn where_it_grew(energy: &shell_energy::ShellEnergy, frames: &[Vec<f64>]) {
    let n = frames.len();
    if n < 3 {
        return;
    }
    let topo = energy.topology();
    let (mut m0, mut m1, mut b0, mut b1) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    energy
        .face_membrane_energies_into(&frames[0], &frames[1], &mut m0)
        .unwrap();
    energy
        .face_membrane_energies_into(&frames[n - 2], &frames[n - 1], &mut m1)
        .unwrap();
    energy
        .hinge_bending_energies_into(&frames[0], &frames[1], &mut b0)
        .unwrap();
    energy
        .hinge_bending_energies_into(&frames[n - 2], &frames[n - 1], &mut b1)
        .unwrap();
    // The hinge energies come unweighted: W = membrane + γ · bending.
    let gamma = energy.params().bending_weight;
    let total = |m: &[f64], b: &[f64]| m.iter().sum::<f64>() + gamma * b.iter().sum::<f64>();
    let (s0, s1) = (total(&m0, &b0), total(&m1, &b1));
    println!(
        "segment energy first {s0:.3e}, last {s1:.3e} (membrane {:.3e} -> {:.3e})",
        m0.iter().sum::<f64>(),
        m1.iter().sum::<f64>()
    );
    let mut f: Vec<usize> = (0..m1.len()).collect();
    f.sort_by(|a, b| (m1[*b] - m0[*b]).total_cmp(&(m1[*a] - m0[*a])));
    for &k in f.iter().take(5) {
        println!(
            "  face {k} {:?}: membrane {:.3e} -> {:.3e}",
            topo.faces()[k],
            m0[k],
            m1[k]
        );
    }
    let th: Vec<Vec<f64>> = frames
        .iter()
        .map(|x| shell_energy::geometry::hinge_dihedral_angles(topo, x))
        .collect();
    let mut h: Vec<usize> = (0..b1.len()).collect();
    h.sort_by(|a, b| (b1[*b] - b0[*b]).total_cmp(&(b1[*a] - b0[*a])));
    for &k in h.iter().take(5) {
        println!(
            "  hinge {k} {:?}: bending (times γ) {:.3e} -> {:.3e}, theta along the path {:?}",
            topo.hinges()[k].vertices,
            gamma * b0[k],
            gamma * b1[k],
            th.iter()
                .map(|t| (t[k] * 100.0).round() / 100.0)
                .collect::<Vec<_>>()
        );
    }
}

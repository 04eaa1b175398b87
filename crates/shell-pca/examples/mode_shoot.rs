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
                "step {k}: {} iterations ({} chord, {} continuation), residual {:.2e} -> {:.2e}, force {:.2e}, {:.2} s",
                r.iterations,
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
            if let shell_pca::geodesic::GeodesicError::Exp2NotConverged { report, .. } = &e {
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

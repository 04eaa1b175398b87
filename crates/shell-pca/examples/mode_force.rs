//! Energy and force along mode 1 of a saved model, `W[X̂, X̂ + t σ W_1]`.
use shell_pca::model::file::load_model;
use shell_pca::model::synth::{Synthesis, Units};
fn main() {
    let path = std::env::args().nth(1).expect("model.npz");
    let model = load_model(path.as_ref()).expect("model");
    let energy = model.energy().expect("energy");
    let sigma = model.sigmas()[0];
    let n = model.mean.len();
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    println!(
        "|W_1| = {:.3e}, sigma = {sigma:.3e}, rms vertex displacement at 1 sigma = {:.3e}",
        norm(&model.modes[0]),
        sigma * norm(&model.modes[0]) / ((n / 3) as f64).sqrt()
    );
    for t in [1.0, 0.3, 0.1, 0.03, 0.01, 0.001] {
        let x = model
            .synthesize(&energy, &[t], Units::Sigma, &Synthesis::Linear)
            .expect("synthesis");
        let w = energy.energy(&model.mean, &x).expect("energy");
        let mut g = vec![0.0; n];
        energy
            .gradient_deformed(&model.mean, &x, &mut g)
            .expect("grad");
        let areas = shell_energy::geometry::face_areas(energy.topology(), &x);
        let a0 = shell_energy::geometry::face_areas(energy.topology(), &model.mean);
        let worst = areas
            .iter()
            .zip(&a0)
            .map(|(a, b)| a / b)
            .fold(f64::INFINITY, f64::min);
        println!(
            "t = {t}: W = {:.4e} (membrane {:.3e}, bending {:.3e}), |dW| = {:.3e}, smallest area ratio {worst:.3e}",
            w.total,
            w.membrane,
            w.bending,
            norm(&g)
        );
    }
}

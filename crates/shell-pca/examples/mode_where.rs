//! Where mode 1 of a saved model lives: the hinges whose bending energy
//! dominates `W[X̂, X̂ + t σ W_1]`, their dihedral angles, the mean's
//! smallest faces, and (given the training folder) the same hinges in the
//! first N inputs: `cargo run --release -p shell-pca --example mode_where --
//! model.npz [t] [folder] [N]`. This is how the collapsed faces behind
//! `shell_pca::defects` were found.
use shell_pca::model::file::load_model;
use shell_pca::model::synth::{Synthesis, Units};
fn main() {
    let path = std::env::args().nth(1).expect("model.npz");
    let t: f64 = std::env::args().nth(2).map_or(0.01, |a| a.parse().unwrap());
    let model = load_model(path.as_ref()).expect("model");
    let energy = model.energy().expect("energy");
    let topo = energy.topology();
    let x = model
        .synthesize(&energy, &[t], Units::Sigma, &Synthesis::Linear)
        .expect("synthesis");
    let mut e = Vec::new();
    energy
        .hinge_bending_energies_into(&model.mean, &x, &mut e)
        .unwrap();
    let th0 = shell_energy::geometry::hinge_dihedral_angles(topo, &model.mean);
    let th1 = shell_energy::geometry::hinge_dihedral_angles(topo, &x);
    let total: f64 = e.iter().sum();
    let mut idx: Vec<usize> = (0..e.len()).collect();
    idx.sort_by(|a, b| e[*b].total_cmp(&e[*a]));
    println!("bending total {total:.3e} over {} hinges", e.len());
    let el = shell_energy::geometry::edge_lengths(topo, &model.mean);
    let mean_len = el.iter().sum::<f64>() / el.len() as f64;
    for &k in idx.iter().take(8) {
        let h = &topo.hinges()[k];
        println!(
            "hinge {k} verts {:?}: W {:.3e} ({:.1}%), theta {:.4} -> {:.4}, edge len / mean {:.3e}",
            h.vertices,
            e[k],
            100.0 * e[k] / total,
            th0[k],
            th1[k],
            el[h.edge as usize] / mean_len
        );
    }
    let folded = th0.iter().filter(|t| t.abs() > 3.0).count();
    for (k, t) in th0.iter().enumerate().filter(|(_, t)| t.abs() > 3.0) {
        println!(
            "folded in the mean: hinge {k} verts {:?} theta {t:.4} -> {:.4}, W {:.3e}",
            topo.hinges()[k].vertices,
            th1[k],
            e[k]
        );
    }
    println!("hinges with |theta| > 3.0 in the mean: {folded}");
    let a = shell_energy::geometry::face_areas(topo, &model.mean);
    let am = a.iter().sum::<f64>() / a.len() as f64;
    let mut ar: Vec<f64> = a.iter().map(|x| x / am).collect();
    ar.sort_by(f64::total_cmp);
    println!(
        "face area / mean: smallest {:.2e} {:.2e} {:.2e}",
        ar[0], ar[1], ar[2]
    );
    let n = model.mean.len() / 3;
    let mut vn: Vec<(f64, usize)> = (0..n)
        .map(|i| {
            (
                (0..3)
                    .map(|c| model.modes[0][3 * i + c].powi(2))
                    .sum::<f64>(),
                i,
            )
        })
        .collect();
    let tot: f64 = vn.iter().map(|p| p.0).sum();
    vn.sort_by(|a, b| b.0.total_cmp(&a.0));
    let top: f64 = vn.iter().take(n / 100).map(|p| p.0).sum();
    if let Some(dir) = std::env::args().nth(3) {
        let files: Vec<std::path::PathBuf> = shell_pca::io::list_mesh_files(dir.as_ref())
            .unwrap()
            .into_iter()
            .take(std::env::args().nth(4).map_or(10, |a| a.parse().unwrap()))
            .collect();
        let set = shell_pca::io::load_mesh_set(&files, &Default::default()).unwrap();
        for (i, s) in set.shape_slices().iter().enumerate() {
            let th = shell_energy::geometry::hinge_dihedral_angles(topo, s);
            let a = shell_energy::geometry::face_areas(topo, s);
            let am = a.iter().sum::<f64>() / a.len() as f64;
            let mn = a.iter().map(|x| x / am).fold(f64::INFINITY, f64::min);
            let w = energy.energy(&model.mean, s).unwrap();
            println!(
                "input {i}: theta at top hinges {:?}, smallest area ratio {mn:.2e}, W[mean, X_i] = {:.3e} (bend {:.3e})",
                idx.iter()
                    .take(4)
                    .map(|&k| (th[k] * 1000.0).round() / 1000.0)
                    .collect::<Vec<_>>(),
                w.total,
                w.bending
            );
        }
    }
    println!(
        "top 1% vertices carry {:.1}% of |W_1|^2; top 5: {:?}",
        100.0 * top / tot,
        &vn[..5].iter().map(|p| p.1).collect::<Vec<_>>()
    );
}

//! How far the hinges of a mesh sequence turn: for two shapes (a path's
//! ends) or a path's frames in order, per step the hinges whose signed
//! dihedral angle turns by more than 90° and 150° (the turn reduced to
//! `(−π, π]`, as the bending energy sees it) and the three that turn most,
//! and the same for the first shape against the last. With `--routes A/ B/`
//! (two folders of frames between the same ends, e.g. a `K = 4` and a
//! `K = 8` geodesic): every hinge whose total turns along the two paths
//! (the sums of its reduced steps) differ by more than `π`, that is, that
//! the two paths turn different ways round.
//!
//! A hinge the two ends fold opposite ways (a registration's folded
//! triangles) can turn either way round, through flat or through the full
//! fold; a path that turns it by nearly `π` within one segment snaps it.
//! Measured on FAUST (sessions 38 and 39, README Performance): the `K = 8`
//! geodesics that take longest are mostly those between registrations that
//! differ by more than 150° at many hinges, whose coarse levels in `K`
//! snap hinges that the `K = 8` path turns the other way; `tr_reg_063 →
//! tr_reg_095`'s `K = 4` and `K = 8` geodesics turn four hinges of a hand
//! different ways round (602–605: −158° against +202°).
//!
//! ```text
//! cargo run --release -p shell-pca --example hinge_turns -- A.ply B.ply
//! cargo run --release -p shell-pca --example hinge_turns -- frames/frame_*.ply
//! cargo run --release -p shell-pca --example hinge_turns -- --routes geo4/ geo8/
//! ```

use std::f64::consts::{PI, TAU};
use std::path::{Path, PathBuf};

use shell_energy::Topology;
use shell_energy::geometry::hinge_dihedral_angles;
use shell_pca::io::{AreaCheck, LoadOptions, MeshSet, list_mesh_files, load_mesh_set};

fn main() {
    let args: Vec<PathBuf> = std::env::args().skip(1).map(PathBuf::from).collect();
    match args.as_slice() {
        [flag, a, b] if flag.as_os_str() == "--routes" => routes(a, b),
        files if files.len() >= 2 && files[0].as_os_str() != "--routes" => steps(files),
        _ => {
            eprintln!(
                "usage: hinge_turns A B [C …] (two shapes, or a path's frames in order)\n       hinge_turns --routes A/ B/ (two paths' frames, the same ends)"
            );
            std::process::exit(2);
        }
    }
}

/// The per-step table of `files` (a path's frames in order).
fn steps(files: &[PathBuf]) {
    // Every frame read as it is (no area check), its connectivity checked
    // against the first's by the set loader.
    let options = LoadOptions {
        area_check: AreaCheck::Allow,
        ..LoadOptions::default()
    };
    let set = load_mesh_set(files, &options).unwrap_or_else(|e| panic!("{e}"));
    let topology = &set.topology;
    let angles: Vec<Vec<f64>> = set
        .shapes
        .iter()
        .map(|x| hinge_dihedral_angles(topology, x))
        .collect();
    println!("| step | hinges turning > 90° | > 150° | most turned (edge: vertices, degrees) |");
    println!("| --- | --- | --- | --- |");
    let steps = (0..angles.len() - 1).map(|i| (format!("{i} → {}", i + 1), i, i + 1));
    let ends = (angles.len() > 2).then(|| ("first → last".to_string(), 0, angles.len() - 1));
    for (label, a, b) in steps.chain(ends) {
        let mut turns: Vec<(f64, usize)> = angles[a]
            .iter()
            .zip(&angles[b])
            .map(|(x, y)| reduced_turn(*x, *y))
            .zip(0..)
            .collect();
        let over = |limit: f64| turns.iter().filter(|(t, _)| t.abs() > limit).count();
        let (right, wide) = (over(PI / 2.0), over(PI * 5.0 / 6.0));
        turns.sort_by(|x, y| y.0.abs().total_cmp(&x.0.abs()));
        let most: Vec<String> = turns
            .iter()
            .take(3)
            .map(|&(t, h)| {
                let hinge = &topology.hinges()[h];
                let [p, q] = topology.edges()[hinge.edge as usize];
                format!("{}: {p} {q}, {:+.0}", hinge.edge, t.to_degrees())
            })
            .collect();
        println!("| {label} | {right} | {wide} | {} |", most.join("; "));
    }
}

/// The hinges that the paths in folders `a` and `b` turn different ways
/// round.
fn routes(a: &Path, b: &Path) {
    let (path_a, path_b) = (load_path(a), load_path(b));
    assert_eq!(
        path_a.faces,
        path_b.faces,
        "{} and {}: other connectivity",
        a.display(),
        b.display()
    );
    let topology = &path_a.topology;
    let (turns_a, turns_b) = (
        total_turns(topology, &path_a),
        total_turns(topology, &path_b),
    );
    let start = hinge_dihedral_angles(topology, &path_a.shapes[0]);
    let end = hinge_dihedral_angles(topology, path_a.shapes.last().expect("two frames"));
    println!(
        "| hinge (edge: vertices) | start | end | A: total, largest step | B: total, largest step |"
    );
    println!("| --- | --- | --- | --- | --- |");
    let deg = |x: f64| format!("{:+.0}°", x.to_degrees());
    let mut rerouted = 0;
    for (h, hinge) in topology.hinges().iter().enumerate() {
        let ((total_a, step_a), (total_b, step_b)) = (turns_a[h], turns_b[h]);
        if (total_a - total_b).abs() > PI {
            rerouted += 1;
            let [p, q] = topology.edges()[hinge.edge as usize];
            println!(
                "| {}: {p} {q} | {} | {} | {}, {} | {}, {} |",
                hinge.edge,
                deg(start[h]),
                deg(end[h]),
                deg(total_a),
                deg(step_a),
                deg(total_b),
                deg(step_b)
            );
        }
    }
    println!(
        "\n{rerouted} of {} hinges turned different ways round ({} frames in {}, {} in {})",
        topology.hinges().len(),
        path_a.shapes.len(),
        a.display(),
        path_b.shapes.len(),
        b.display()
    );
}

/// The frames in folder `dir`, in natural order (at least two).
fn load_path(dir: &Path) -> MeshSet {
    let files = list_mesh_files(dir).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        files.len() >= 2,
        "{}: a path needs two frames",
        dir.display()
    );
    load_mesh_set(&files, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// Per hinge: its total turn along `path` (the sum of its reduced steps)
/// and its largest single step.
fn total_turns(topology: &Topology, path: &MeshSet) -> Vec<(f64, f64)> {
    let angles: Vec<Vec<f64>> = path
        .shapes
        .iter()
        .map(|x| hinge_dihedral_angles(topology, x))
        .collect();
    (0..topology.hinges().len())
        .map(|h| {
            angles
                .windows(2)
                .fold((0.0, 0.0), |(total, largest): (f64, f64), w| {
                    let step = reduced_turn(w[0][h], w[1][h]);
                    let largest = if step.abs() > largest.abs() {
                        step
                    } else {
                        largest
                    };
                    (total + step, largest)
                })
        })
        .collect()
}

/// `to − from` reduced to `(−π, π]`.
fn reduced_turn(from: f64, to: f64) -> f64 {
    let t = (to - from).rem_euclid(TAU);
    if t > PI { t - TAU } else { t }
}

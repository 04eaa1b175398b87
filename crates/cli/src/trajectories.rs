//! `shellpca trajectories`: where vertices travel along a mode (the paper's
//! figure 3). For one or two models (typically the Shell and the Euclidean
//! model of one set) it traces a few well-spread vertices that move most
//! along the stored path of a mode — the shot path of a Shell model where
//! it was reached, the linear one otherwise — projected onto the plane of
//! the two largest principal axes of the first model's mean, over that
//! mean's vertices in grey. Linear paths are straight lines; geodesic
//! (shot) paths of an articulation curve. The Shell panel also shows its
//! linear path, faintly, for comparison.
//!
//! It prints, per model, how far the traced paths bend off their chords:
//! the largest distance of a path's points from the straight segment
//! between its ends, as a fraction of that segment's length, averaged over
//! the traced vertices (0 for a linear path).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use nalgebra::{Matrix3, Vector3};
use plotters::coord::Shift;
use plotters::prelude::*;
use shell_pca::model::file::load_model;
use shell_pca::model::{ModelKind, ShapeModel};

use crate::plot::{FAMILY, render_png, render_svg};

#[derive(Debug, Args)]
pub struct TrajectoriesArgs {
    /// One or two model files (say the Shell and the Euclidean model of a
    /// set, built with mode paths), drawn side by side.
    #[arg(required = true, num_args = 1..=2)]
    models: Vec<PathBuf>,
    /// The mode (1 = the first).
    #[arg(long, default_value_t = 1)]
    mode: usize,
    /// How many vertices to trace: spread over the surface, among those
    /// that move most along the first model's path.
    #[arg(long, default_value_t = 40)]
    vertices: usize,
    /// Output PNG; the same figure as SVG is written beside it.
    #[arg(short, long)]
    output: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// The frames of one model's path of `mode` that can be drawn: the shot
/// path's reached frames around the mean for a Shell model that has one,
/// else the linear path; with the σ range they span and what they are.
struct PathFrames<'a> {
    frames: Vec<&'a [f64]>,
    linear: Vec<&'a [f64]>,
    sigma: (f64, f64),
    shot: bool,
    cut_short: bool,
}

fn path_frames<'a>(model: &'a ShapeModel, mode: usize, file: &Path) -> Result<PathFrames<'a>> {
    let paths = model.mode_paths.as_ref().ok_or_else(|| {
        anyhow!(
            "{} has no stored mode paths (build it with --paths auto or both)",
            file.display()
        )
    })?;
    if mode == 0 || mode > paths.linear.len() {
        bail!(
            "{} has paths for modes 1..={}, not mode {mode}",
            file.display(),
            paths.linear.len()
        );
    }
    let k = mode - 1;
    let linear: Vec<&[f64]> = paths.linear[k].iter().map(Vec::as_slice).collect();
    let n = linear.len();
    let centre = n / 2;
    let shot = match (&paths.shot, &paths.shot_converged) {
        (Some(shot), Some(ok)) if model.kind == ModelKind::Shell => Some((&shot[k], &ok[k])),
        _ => None,
    };
    let (frames, lo, hi) = match shot {
        Some((shot, ok)) => {
            let mut lo = centre;
            while lo > 0 && ok[lo - 1] {
                lo -= 1;
            }
            let mut hi = centre;
            while hi + 1 < n && ok[hi + 1] {
                hi += 1;
            }
            let frames = shot[lo..=hi].iter().map(Vec::as_slice).collect();
            (frames, lo, hi)
        }
        None => (linear.clone(), 0, n - 1),
    };
    Ok(PathFrames {
        frames,
        linear,
        sigma: (paths.sigma_values[lo], paths.sigma_values[hi]),
        shot: shot.is_some(),
        cut_short: lo > 0 || hi + 1 < n,
    })
}

fn point(x: &[f64], v: usize) -> Vector3<f64> {
    Vector3::new(x[3 * v], x[3 * v + 1], x[3 * v + 2])
}

/// The unit axes of the two largest principal directions of the vertices
/// of `x`, each signed so that its largest component is positive, and the
/// centroid.
fn principal_plane(x: &[f64]) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let n = x.len() / 3;
    let c = (0..n).map(|v| point(x, v)).sum::<Vector3<f64>>() / n as f64;
    let mut cov = Matrix3::zeros();
    for v in 0..n {
        let d = point(x, v) - c;
        cov += d * d.transpose();
    }
    let eig = cov.symmetric_eigen();
    let mut order = [0, 1, 2];
    order.sort_by(|a, b| eig.eigenvalues[*b].total_cmp(&eig.eigenvalues[*a]));
    let axis = |i: usize| {
        let a: Vector3<f64> = eig.eigenvectors.column(order[i]).into();
        let big = (0..3)
            .max_by(|p, q| a[*p].abs().total_cmp(&a[*q].abs()))
            .unwrap_or(0);
        if a[big] < 0.0 { -a } else { a }
    };
    (axis(0), axis(1), c)
}

/// Up to `count` vertices among those that move at least 30 % of the
/// largest distance from the first to the last frame, greedily spread: each
/// at least a radius (starting at 5 % of the diagonal, halved when too few
/// are found) from those already picked, largest motion first.
fn pick_vertices(mean: &[f64], frames: &[&[f64]], count: usize) -> Vec<usize> {
    let n = mean.len() / 3;
    let (first, last) = (frames[0], frames[frames.len() - 1]);
    let moved: Vec<f64> = (0..n)
        .map(|v| (point(last, v) - point(first, v)).norm())
        .collect();
    let max = moved.iter().copied().fold(0.0, f64::max);
    let mut candidates: Vec<usize> = (0..n).filter(|&v| moved[v] >= 0.3 * max).collect();
    candidates.sort_by(|a, b| moved[*b].total_cmp(&moved[*a]));
    let diag = shell_energy::geometry::bounding_box_diagonal(mean);
    let mut radius = 0.05 * diag;
    let mut picked: Vec<usize> = Vec::new();
    for _ in 0..5 {
        for &v in &candidates {
            if picked.len() >= count {
                break;
            }
            let p = point(mean, v);
            if picked
                .iter()
                .all(|&q| (point(mean, q) - p).norm() >= radius)
            {
                picked.push(v);
            }
        }
        if picked.len() >= count {
            break;
        }
        radius *= 0.5;
    }
    picked
}

/// Mean over `vertices` of the largest distance of the vertex's positions
/// in `frames` from the segment between its first and last one, relative
/// to that segment's length.
fn chord_deviation(frames: &[&[f64]], vertices: &[usize]) -> f64 {
    let mut sum = 0.0;
    let mut counted = 0;
    for &v in vertices {
        let a = point(frames[0], v);
        let b = point(frames[frames.len() - 1], v);
        let chord = b - a;
        let len = chord.norm();
        if len <= 0.0 {
            continue;
        }
        let u = chord / len;
        let worst = frames
            .iter()
            .map(|x| {
                let d = point(x, v) - a;
                (d - u * d.dot(&u).clamp(0.0, len)).norm()
            })
            .fold(0.0, f64::max);
        sum += worst / len;
        counted += 1;
    }
    if counted == 0 {
        0.0
    } else {
        sum / counted as f64
    }
}

/// One panel, in the figure plane.
struct Panel {
    title: String,
    colour: RGBColor,
    outline: Vec<(f64, f64)>,
    paths: Vec<Vec<(f64, f64)>>,
    straight: Vec<Vec<(f64, f64)>>,
}

const PANEL: u32 = 640;

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing the figure: {e}");
    let all = p
        .outline
        .iter()
        .chain(p.paths.iter().flatten())
        .chain(p.straight.iter().flatten());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in all {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    // Equal scales on both axes: widen the shorter range about its middle.
    let half = 0.53 * (x1 - x0).max(y1 - y0).max(f64::MIN_POSITIVE);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (FAMILY, 19))
        .margin(10)
        .build_cartesian_2d(cx - half..cx + half, cy - half..cy + half)
        .map_err(err)?;
    chart
        .draw_series(
            p.outline
                .iter()
                .map(|&q| Pixel::new(q, RGBColor(190, 190, 190))),
        )
        .map_err(err)?;
    let faint = p.colour.mix(0.35);
    for s in &p.straight {
        chart
            .draw_series(LineSeries::new(s.clone(), faint.stroke_width(1)))
            .map_err(err)?;
    }
    for path in &p.paths {
        chart
            .draw_series(LineSeries::new(path.clone(), p.colour.stroke_width(2)))
            .map_err(err)?;
    }
    chart
        .draw_series(
            p.paths
                .iter()
                .filter_map(|path| path.get(path.len() / 2))
                .map(|&q| Circle::new(q, 2, BLACK.filled())),
        )
        .map_err(err)?;
    Ok(())
}

fn draw_figure<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, panels: &[Panel]) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing the figure: {e}");
    root.fill(&WHITE).map_err(err)?;
    for (area, p) in root.split_evenly((1, panels.len())).iter().zip(panels) {
        draw_panel(area, p)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

pub fn trajectories(args: &TrajectoriesArgs) -> Result<()> {
    let models: Vec<ShapeModel> = args
        .models
        .iter()
        .map(|f| load_model(f).with_context(|| format!("cannot read {}", f.display())))
        .collect::<Result<_>>()?;
    if models.len() == 2 && models[0].faces != models[1].faces {
        bail!(
            "{} and {} are models of different meshes",
            args.models[0].display(),
            args.models[1].display()
        );
    }
    let paths: Vec<PathFrames> = models
        .iter()
        .zip(&args.models)
        .map(|(m, f)| path_frames(m, args.mode, f))
        .collect::<Result<_>>()?;
    let reference = &models[0].mean;
    let vertices = pick_vertices(reference, &paths[0].frames, args.vertices.max(1));
    let (e1, e2, centre) = principal_plane(reference);
    let mut panels = Vec::new();
    let mut bends = Vec::new();
    for (i, (model, path)) in models.iter().zip(&paths).enumerate() {
        // The second model in the first one's frame: one rigid motion for
        // its whole path, so the path's own motion stays.
        let motion = (i > 0).then(|| shell_pca::align::rigid_alignment(&model.mean, reference));
        let place = |x: &[f64]| match &motion {
            Some(m) => m.apply(x),
            None => x.to_vec(),
        };
        let project = |x: &[f64], v: usize| {
            let d = point(x, v) - centre;
            (d.dot(&e1), d.dot(&e2))
        };
        let frames: Vec<Vec<f64>> = path.frames.iter().map(|x| place(x)).collect();
        let mean = place(&model.mean);
        let trace = |frames: &[Vec<f64>]| -> Vec<Vec<(f64, f64)>> {
            vertices
                .iter()
                .map(|&v| frames.iter().map(|x| project(x, v)).collect())
                .collect()
        };
        let straight = if path.shot {
            let linear: Vec<Vec<f64>> = path.linear.iter().map(|x| place(x)).collect();
            trace(&linear)
        } else {
            Vec::new()
        };
        let refs: Vec<&[f64]> = frames.iter().map(Vec::as_slice).collect();
        let bend = chord_deviation(&refs, &vertices);
        let (lo, hi) = path.sigma;
        let title = format!(
            "{} mode {}: {} path {lo:+}σ … {hi:+}σ{}",
            model.kind.name(),
            args.mode,
            if path.shot { "shot" } else { "linear" },
            if path.cut_short {
                " (the rest not reached)"
            } else {
                ""
            }
        );
        panels.push(Panel {
            title,
            colour: match model.kind {
                ModelKind::Shell => RGBColor(200, 40, 40),
                ModelKind::Euclidean => RGBColor(40, 80, 200),
            },
            // At most ~3000 outline points (keeps the SVG small).
            outline: (0..mean.len() / 3)
                .step_by((mean.len() / 3).div_ceil(3000).max(1))
                .map(|v| project(&mean, v))
                .collect(),
            paths: trace(&frames),
            straight,
        });
        bends.push((model.kind.name(), path.shot, bend, path.sigma));
    }
    let size = (PANEL * panels.len() as u32, PANEL);
    let png = render_png(size, |root| draw_figure(root, &panels))?;
    let svg = render_svg(size, |root| draw_figure(root, &panels))?;
    let svg_path = args.output.with_extension("svg");
    crate::model::write_file(&args.output, &png)?;
    crate::model::write_file(&svg_path, svg.as_bytes())?;
    if args.json {
        let v = serde_json::json!({
            "output": args.output,
            "svg": svg_path,
            "mode": args.mode,
            "vertices": vertices,
            "models": bends.iter().map(|(kind, shot, bend, (lo, hi))| serde_json::json!({
                "kind": kind, "shot": shot, "chord_deviation": bend, "sigma_range": [lo, hi],
            })).collect::<Vec<_>>(),
        });
        println!("{v}");
    } else {
        for (kind, shot, bend, (lo, hi)) in &bends {
            println!(
                "{kind} mode {}: {} path {lo:+}σ … {hi:+}σ; the {} traced vertices bend {:.1} % of their chord off it",
                args.mode,
                if *shot { "shot" } else { "linear" },
                vertices.len(),
                100.0 * bend
            );
        }
        println!("wrote {} and {}", args.output.display(), svg_path.display());
    }
    Ok(())
}

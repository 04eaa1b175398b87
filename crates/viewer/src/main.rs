//! `shellpca-viewer`: the desktop viewer.
//!
//! ```text
//! shellpca-viewer                          # the bundled demo models
//! shellpca-viewer shell.npz euclidean.npz  # two models side by side
//! shellpca-viewer shapes/                  # a mesh set (Euclidean PCA on the spot)
//! shellpca-viewer shell.npz --mode 1 --sigma 2 --path shot --screenshot out.png
//! shellpca-viewer shell.npz euclidean.npz --path shot --grid modes.png   # a figure
//! ```

#[cfg(not(target_arch = "wasm32"))]
fn main() -> anyhow::Result<()> {
    native::main()
}

#[cfg(target_arch = "wasm32")]
fn main() {
    shellpca_viewer::web::start();
}

#[cfg(not(target_arch = "wasm32"))]
mod native {
    use std::path::PathBuf;

    use anyhow::{Context, anyhow, bail};
    use clap::{Parser, ValueEnum};
    use shellpca_viewer::app::GridPlan;
    use shellpca_viewer::colour::Field;
    use shellpca_viewer::open::{demo_models, open_paths};
    use shellpca_viewer::scene::PathKind;
    use shellpca_viewer::{StartOptions, ViewerApp};

    #[derive(Clone, Copy, ValueEnum)]
    enum PathArg {
        Linear,
        Shot,
    }

    #[derive(Clone, Copy, ValueEnum)]
    enum FieldArg {
        None,
        Membrane,
        Bending,
        Displacement,
    }

    /// Interactive viewer for shell PCA models: mode sliders, linear and
    /// shot mode paths, energy colour maps, Shell vs Euclidean side by side.
    #[derive(Parser)]
    #[command(name = "shellpca-viewer", version)]
    struct Args {
        /// One or two model files (.npz), one mesh, or a mesh set (folder
        /// or files). Default: the bundled demo models.
        paths: Vec<PathBuf>,
        /// Mode to set (1-based) and to animate.
        #[arg(long)]
        mode: Option<usize>,
        /// Value of --mode in σ units.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        sigma: f64,
        /// Mode paths to scrub.
        #[arg(long, value_enum, default_value = "linear")]
        path: PathArg,
        /// Colour map.
        #[arg(long, value_enum, default_value = "none")]
        colour: FieldArg,
        /// Wireframe overlay.
        #[arg(long)]
        wireframe: bool,
        /// Start the animation along --mode.
        #[arg(long)]
        play: bool,
        /// Save a screenshot of the first settled frame as PNG, then quit.
        #[arg(long)]
        screenshot: Option<PathBuf>,
        /// Render a figure of mode paths to this PNG, then quit: one row per
        /// mode (and per model, when two are shown), one column per value
        /// of --grid-sigmas.
        #[arg(long)]
        grid: Option<PathBuf>,
        /// Modes of --grid (1-based, comma-separated).
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        grid_modes: Vec<usize>,
        /// σ values of --grid (comma-separated).
        #[arg(
            long,
            value_delimiter = ',',
            allow_hyphen_values = true,
            default_value = "-2,-1,0,1,2"
        )]
        grid_sigmas: Vec<f64>,
        /// Window size in points, WIDTHxHEIGHT.
        #[arg(long, default_value = "1280x800")]
        size: String,
    }

    pub fn main() -> anyhow::Result<()> {
        let args = Args::parse();
        let (w, h) = args
            .size
            .split_once('x')
            .and_then(|(w, h)| Some((w.parse::<f32>().ok()?, h.parse::<f32>().ok()?)))
            .with_context(|| format!("--size {:?}: expected WIDTHxHEIGHT", args.size))?;
        let models = if args.paths.is_empty() {
            demo_models()?
        } else {
            open_paths(&args.paths)?
        };
        // Unattended runs must not quietly render the mean instead.
        let modes = models.iter().map(|m| m.mode_count()).max().unwrap_or(0);
        let check = |m: usize, flag: &str| {
            if m == 0 || m > modes {
                bail!("{flag} {m}: the model has modes 1 to {modes}");
            }
            Ok(())
        };
        if let Some(m) = args.mode {
            check(m, "--mode")?;
        }
        if args.grid.is_some() {
            if args.grid_modes.is_empty() || args.grid_sigmas.is_empty() {
                bail!("--grid needs at least one mode and one sigma value");
            }
            for &m in &args.grid_modes {
                check(m, "--grid-modes")?;
            }
        }
        let start = StartOptions {
            mode: args.mode,
            sigma: args.sigma,
            path: match args.path {
                PathArg::Linear => PathKind::Linear,
                PathArg::Shot => PathKind::Shot,
            },
            field: match args.colour {
                FieldArg::None => Field::None,
                FieldArg::Membrane => Field::Membrane,
                FieldArg::Bending => Field::Bending,
                FieldArg::Displacement => Field::Displacement,
            },
            wireframe: args.wireframe,
            play: args.play,
            screenshot: args.screenshot,
            grid: args.grid.map(|path| GridPlan {
                path,
                modes: args.grid_modes,
                sigmas: args.grid_sigmas,
            }),
        };
        let options = eframe::NativeOptions {
            viewport: eframe::egui::ViewportBuilder::default()
                .with_inner_size([w, h])
                .with_title("shellpca viewer"),
            depth_buffer: 24,
            ..Default::default()
        };
        eframe::run_native(
            "shellpca viewer",
            options,
            Box::new(move |cc| Ok(Box::new(ViewerApp::new(cc, models, start)))),
        )
        .map_err(|e| anyhow!("the viewer window failed: {e}"))
    }
}

//! # shellpca-viewer
//!
//! Interactive viewer for shell PCA models (`.npz` files written by
//! `shellpca build`), on the desktop and in the browser (wasm32, wgpu on
//! WebGL2), with the same code.
//!
//! What it shows: the mean, one slider per mode in σ units along the
//! model's stored linear or shot (nonlinear) mode paths — scrubbed, never
//! solved ([`scene`]) —, a looping animation along one mode, a Shell and a
//! Euclidean model side by side with one camera, colour maps of membrane
//! and bending energy density or displacement ([`colour`]), and the
//! explained-variance plot ([`plot`]).
//!
//! Modules, one concept each: [`scene`] (a loaded model and the shapes it
//! shows), [`colour`] (fields and ramp), [`mesh`] (normals and the GPU
//! vertex array), [`camera`] (orbit camera), [`render`] (wgpu pipeline and
//! paint callback), [`app`] (the eframe app), [`open`] (files and the
//! bundled demo), [`export`] (PNG).
//!
//! The CPU side needs no GPU and is usable on its own:
//!
//! ```
//! use shellpca_viewer::colour::{Field, FieldBuffers};
//! use shellpca_viewer::open::demo_models;
//! use shellpca_viewer::scene::PathKind;
//!
//! let models = demo_models()?; // Shell, then Euclidean
//! let shell = &models[0];
//! let mut shape = Vec::new();
//! // Mode 1 at +1.5σ along the stored shot path.
//! let status = shell.shape_into(&[1.5], PathKind::Shot, &mut shape);
//! assert_eq!(shape.len(), shell.model.mean.len());
//! assert!(!status.clamped && !status.linear_fallback);
//! // Its membrane energy density per face, relative to the mean.
//! let mut field = FieldBuffers::default();
//! field.evaluate(shell, &shape, Field::Membrane)?;
//! assert_eq!(field.values.len(), shell.model.faces.len());
//! assert!(field.max() > 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod app;
pub mod camera;
pub mod colour;
pub mod export;
pub mod mesh;
pub mod open;
pub mod plot;
pub mod render;
pub mod scene;
#[cfg(target_arch = "wasm32")]
pub mod web;

pub use app::{StartOptions, ViewerApp};

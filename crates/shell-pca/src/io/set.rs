//! Loading a set of meshes in dense correspondence.

use std::cmp::Ordering;
use std::path::{Path, PathBuf};

use shell_energy::Topology;
use shell_energy::geometry::first_degenerate_face;

use super::error::MeshError;
use super::mesh::PolygonMesh;
use super::{LoadOptions, MeshFormat, read_polygon_mesh};

/// Something worth telling the user that did not stop the load.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LoadWarning {
    /// Polygons with more than three corners were fan-triangulated (the same
    /// way in every shape of the set).
    Triangulated {
        /// The set's first file.
        path: PathBuf,
        /// How many polygons (per shape).
        polygons: usize,
        /// Triangles after triangulation.
        triangles: usize,
    },
}

impl std::fmt::Display for LoadWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Triangulated {
                path,
                polygons,
                triangles,
            } => write!(
                f,
                "{}: {polygons} polygons with more than 3 corners were fan-triangulated \
                 ({triangles} triangles), identically in every shape",
                path.display()
            ),
        }
    }
}

/// Shapes sharing one validated connectivity.
#[derive(Debug, Clone)]
pub struct MeshSet {
    /// The files, in load order.
    pub paths: Vec<PathBuf>,
    /// Triangles shared by all shapes.
    pub faces: Vec<[usize; 3]>,
    /// The validated topology of `faces`.
    pub topology: Topology,
    /// One position vector (`3n`, interleaved) per shape.
    pub shapes: Vec<Vec<f64>>,
    /// Non-fatal findings (e.g. triangulation).
    pub warnings: Vec<LoadWarning>,
}

impl MeshSet {
    /// Number of shapes.
    pub fn len(&self) -> usize {
        self.shapes.len()
    }

    /// True if there are no shapes (never the case for a loaded set).
    pub fn is_empty(&self) -> bool {
        self.shapes.is_empty()
    }

    /// Number of vertices per shape.
    pub fn vertex_count(&self) -> usize {
        self.topology.vertex_count()
    }

    /// The shapes as slices.
    pub fn shape_slices(&self) -> Vec<&[f64]> {
        self.shapes.iter().map(Vec::as_slice).collect()
    }

    /// The set without the shapes at `indices` (and their paths); indices
    /// out of range are ignored.
    pub fn without_shapes(mut self, indices: &[usize]) -> Self {
        let mut k = 0;
        self.shapes.retain(|_| {
            k += 1;
            !indices.contains(&(k - 1))
        });
        let mut k = 0;
        self.paths.retain(|_| {
            k += 1;
            !indices.contains(&(k - 1))
        });
        self
    }
}

/// "Natural" order of file names: digit runs compare as numbers, so
/// `2.obj < 10.obj`; ties fall back to plain byte order.
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (ab, bb) = (a.as_bytes(), b.as_bytes());
    let (mut i, mut j) = (0, 0);
    while i < ab.len() && j < bb.len() {
        if ab[i].is_ascii_digit() && bb[j].is_ascii_digit() {
            let si = i;
            while i < ab.len() && ab[i].is_ascii_digit() {
                i += 1;
            }
            let sj = j;
            while j < bb.len() && bb[j].is_ascii_digit() {
                j += 1;
            }
            let na = a[si..i].trim_start_matches('0');
            let nb = b[sj..j].trim_start_matches('0');
            let ord = na.len().cmp(&nb.len()).then_with(|| na.cmp(nb));
            if ord != Ordering::Equal {
                return ord;
            }
        } else {
            let ord = ab[i].cmp(&bb[j]);
            if ord != Ordering::Equal {
                return ord;
            }
            i += 1;
            j += 1;
        }
    }
    (ab.len() - i).cmp(&(bb.len() - j)).then_with(|| a.cmp(b))
}

/// The mesh files of a folder (known extensions), in natural order.
pub fn list_mesh_files(dir: &Path) -> Result<Vec<PathBuf>, MeshError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| MeshError::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && MeshFormat::from_path(p).is_ok())
        .collect();
    files.sort_by(|a, b| {
        let name = |p: &PathBuf| p.file_name().map(|n| n.to_string_lossy().into_owned());
        natural_cmp(&name(a).unwrap_or_default(), &name(b).unwrap_or_default())
    });
    if files.is_empty() {
        return Err(MeshError::EmptySet {
            path: dir.to_path_buf(),
        });
    }
    Ok(files)
}

/// Expands the inputs: a single folder becomes its mesh files in natural
/// order; files are kept in the order given.
pub fn resolve_inputs(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, MeshError> {
    match inputs {
        [] => Err(MeshError::EmptySet {
            path: PathBuf::from("."),
        }),
        [dir] if dir.is_dir() => list_mesh_files(dir),
        files => {
            let mut out = Vec::new();
            for f in files {
                if f.is_dir() {
                    out.extend(list_mesh_files(f)?);
                } else {
                    out.push(f.clone());
                }
            }
            Ok(out)
        }
    }
}

/// Loads a folder or a list of files as one set in correspondence.
///
/// Every shape must have the first file's vertex count and exactly its
/// polygon list (checked polygon by polygon before triangulation); the
/// faces must form a valid [`Topology`]; with
/// [`super::AreaCheck::RequirePositive`] no face of any shape may have zero
/// area (every input of a mean is a reference shape).
pub fn load_mesh_set(inputs: &[PathBuf], options: &LoadOptions) -> Result<MeshSet, MeshError> {
    let paths = resolve_inputs(inputs)?;
    let mut polys: Vec<PolygonMesh> = Vec::with_capacity(paths.len());
    for path in &paths {
        let mesh = read_polygon_mesh(path, options)?;
        if let Some(first) = polys.first() {
            check_same_connectivity(first, &paths[0], &mesh, path)?;
        }
        polys.push(mesh);
    }
    let first_path = paths[0].clone();
    let mut shapes = Vec::with_capacity(polys.len());
    let mut faces = Vec::new();
    let mut triangulated = 0;
    for (k, p) in polys.into_iter().enumerate() {
        let mesh = p.triangulate();
        if k == 0 {
            faces = mesh.faces;
            triangulated = mesh.triangulated_polygons;
        }
        shapes.push(mesh.positions);
    }
    let topology =
        Topology::new(shapes[0].len() / 3, &faces).map_err(|source| MeshError::Topology {
            path: first_path.clone(),
            source,
        })?;
    if options.area_check == super::AreaCheck::RequirePositive {
        for (path, x) in paths.iter().zip(&shapes) {
            if let Some((face, area)) = first_degenerate_face(&topology, x) {
                return Err(MeshError::ZeroAreaFace {
                    path: path.clone(),
                    face,
                    area,
                });
            }
        }
    }
    let mut warnings = Vec::new();
    if triangulated > 0 {
        warnings.push(LoadWarning::Triangulated {
            path: first_path,
            polygons: triangulated,
            triangles: faces.len(),
        });
    }
    Ok(MeshSet {
        paths,
        faces,
        topology,
        shapes,
        warnings,
    })
}

fn check_same_connectivity(
    first: &PolygonMesh,
    first_path: &Path,
    mesh: &PolygonMesh,
    path: &Path,
) -> Result<(), MeshError> {
    if mesh.vertex_count() != first.vertex_count() {
        return Err(MeshError::VertexCountMismatch {
            path: path.to_path_buf(),
            first: first_path.to_path_buf(),
            expected: first.vertex_count(),
            found: mesh.vertex_count(),
        });
    }
    if mesh.polygons.len() != first.polygons.len() {
        return Err(MeshError::FaceCountMismatch {
            path: path.to_path_buf(),
            first: first_path.to_path_buf(),
            expected: first.polygons.len(),
            found: mesh.polygons.len(),
        });
    }
    if let Some((face, (a, b))) = first
        .polygons
        .iter()
        .zip(&mesh.polygons)
        .enumerate()
        .find(|(_, (a, b))| a != b)
    {
        return Err(MeshError::FaceMismatch {
            path: path.to_path_buf(),
            first: first_path.to_path_buf(),
            face,
            expected: a.clone(),
            found: b.clone(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::natural_cmp;

    #[test]
    fn natural_order() {
        let mut v = vec![
            "10.obj",
            "2.obj",
            "1.obj",
            "a10",
            "a9",
            "mesh_0004",
            "mesh_0000",
        ];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(
            v,
            [
                "1.obj",
                "2.obj",
                "10.obj",
                "a9",
                "a10",
                "mesh_0000",
                "mesh_0004"
            ]
        );
    }
}

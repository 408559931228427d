//! Export for ParaView and scripts (`kcview scenario … --vtu DIR`): every frame of a run as a
//! VTK XML unstructured grid (`.vtu`, written with `vtkio`), a `.pvd` collection that indexes
//! them by simulated time, and the fragment table of every frame in one CSV.
//!
//! | file | content |
//! |---|---|
//! | `NAME_FFFFFF.vtu` | frame F: the points (current positions), one hexahedron per living element, one vertex cell per point no living element holds (free debris, and points whose elements all died), and the point data: every recorded field, `displacement` (x − X) and `material` (the material's index in the scenario) |
//! | `NAME.pvd` | the collection: one `DataSet` per frame with its simulated time (s), rewritten after every frame, so that a run stopped early leaves a readable series |
//! | `NAME.fragments.csv` | with fracture: one row per fragment and frame, `step,time_s,` then the columns of the end-of-run fragment table ([`crate::fracture::CSV_HEADER`]) |
//!
//! Each `.vtu` is written to a `.part` file first and renamed, so a reader never sees half a
//! frame. Coordinates and fields are f32, as recorded.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataSet, UnstructuredGridPiece, Version,
    VertexNumbers, Vtk,
};

use crate::mesh::Mesh;
use crate::record::Frame;

/// Why the export could not be written; each names its file.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// A file or the folder could not be created or written.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// vtkio could not encode or write a frame.
    #[error("cannot write the VTK file {}: {source}", path.display())]
    Vtk {
        /// The `.vtu` file.
        path: PathBuf,
        /// vtkio's error.
        source: Box<vtkio::xml::Error>,
    },
    /// A frame does not fit the mesh the export was made for.
    #[error("frame at step {step} has {found} points, the mesh {expected}")]
    Points {
        /// The frame's step.
        step: u64,
        /// Points in the frame.
        found: usize,
        /// Nodes of the mesh.
        expected: usize,
    },
}

/// The export of one run.
#[derive(Debug)]
pub struct Exporter {
    dir: PathBuf,
    name: String,
    hexes: Vec<[usize; 8]>,
    reference: Vec<[f32; 3]>,
    material: Vec<i32>,
    alive: Vec<bool>,
    /// (simulated time, file name) of every frame written.
    datasets: Vec<(f64, String)>,
    fragments: Option<BufWriter<File>>,
}

impl Exporter {
    /// An export of the run of `mesh` (material index per point `material`) into `dir`
    /// (created if missing), its files named after `name`; with `fracture` the fragment CSV
    /// is opened with its header. Fails here, before any step, if `dir` cannot be written.
    pub fn create(
        dir: &Path,
        name: &str,
        mesh: &Mesh,
        material: &[u16],
        fracture: bool,
    ) -> Result<Exporter, ExportError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| ExportError::Io { path, source }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let fragments = if fracture {
            let path = dir.join(format!("{name}.fragments.csv"));
            let mut file = BufWriter::new(File::create(&path).map_err(io(&path))?);
            writeln!(file, "step,time_s,{}", crate::fracture::CSV_HEADER).map_err(io(&path))?;
            Some(file)
        } else {
            None
        };
        Ok(Exporter {
            dir: dir.to_path_buf(),
            name: name.to_string(),
            hexes: mesh.hexes.clone(),
            reference: mesh.nodes.iter().map(crate::frame::to_f32).collect(),
            material: material.iter().map(|&m| i32::from(m)).collect(),
            alive: vec![true; mesh.hexes.len()],
            datasets: Vec::new(),
            fragments,
        })
    }

    /// The `.pvd` collection.
    pub fn collection(&self) -> PathBuf {
        self.dir.join(format!("{}.pvd", self.name))
    }

    /// Frames written so far.
    pub fn frames(&self) -> usize {
        self.datasets.len()
    }

    /// Writes one frame: its `.vtu`, the collection, and its fragment rows.
    pub fn write(&mut self, frame: &Frame) -> Result<(), ExportError> {
        let n = self.reference.len();
        if frame.positions.len() != n {
            return Err(ExportError::Points {
                step: frame.step,
                found: frame.positions.len(),
                expected: n,
            });
        }
        if let Some(alive) = &frame.elements_alive {
            self.alive.clone_from(alive);
        }
        let file = format!("{}_{:06}.vtu", self.name, self.datasets.len());
        let path = self.dir.join(&file);
        let part = path.with_extension("vtu.part");
        let vtk = Vtk {
            version: Version::new_xml(1, 0),
            byte_order: ByteOrder::LittleEndian,
            title: format!("{} at t = {:e} s", self.name, frame.time),
            file_path: None,
            data: DataSet::inline(self.piece(frame)),
        };
        let vtk_err = |source| ExportError::Vtk {
            path: path.clone(),
            source: Box::new(source),
        };
        vtk.try_into_xml_format(vtkio::xml::Compressor::None, 0)
            .and_then(|xml| xml.export(&part))
            .map_err(vtk_err)?;
        std::fs::rename(&part, &path).map_err(|source| ExportError::Io {
            path: path.clone(),
            source,
        })?;
        self.datasets.push((frame.time, file));
        self.write_collection()?;
        self.write_fragments(frame)
    }

    /// The grid of a frame: living hexahedra, a vertex cell for every point outside them, and
    /// the point data.
    fn piece(&self, frame: &Frame) -> UnstructuredGridPiece {
        let n = self.reference.len();
        let mut held = vec![false; n];
        let mut connectivity = Vec::new();
        let mut offsets = Vec::new();
        let mut types = Vec::new();
        for (hex, _) in self.hexes.iter().zip(&self.alive).filter(|(_, &a)| a) {
            for &node in hex {
                held[node] = true;
                connectivity.push(node as u64);
            }
            offsets.push(connectivity.len() as u64);
            types.push(CellType::Hexahedron);
        }
        for (i, _) in held.iter().enumerate().filter(|(_, &h)| !h) {
            connectivity.push(i as u64);
            offsets.push(connectivity.len() as u64);
            types.push(CellType::Vertex);
        }
        let displacement: Vec<f32> = frame
            .positions
            .iter()
            .zip(&self.reference)
            .flat_map(|(x, r)| [x[0] - r[0], x[1] - r[1], x[2] - r[2]])
            .collect();
        let mut point: Vec<Attribute> = frame
            .fields
            .iter()
            .map(|(name, values)| Attribute::scalars(name.as_str(), 1).with_data(values.clone()))
            .collect();
        point.push(Attribute::vectors("displacement").with_data(displacement));
        point.push(Attribute::scalars("material", 1).with_data(self.material.clone()));
        UnstructuredGridPiece {
            points: frame
                .positions
                .iter()
                .flatten()
                .copied()
                .collect::<Vec<f32>>()
                .into(),
            cells: Cells {
                cell_verts: VertexNumbers::XML {
                    connectivity,
                    offsets,
                },
                types,
            },
            data: Attributes {
                point,
                cell: Vec::new(),
            },
        }
    }

    /// Rewrites the `.pvd` collection with every frame written so far.
    fn write_collection(&self) -> Result<(), ExportError> {
        let path = self.collection();
        let mut text = String::from(
            "<?xml version=\"1.0\"?>\n\
             <VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for (time, file) in &self.datasets {
            text.push_str(&format!(
                "    <DataSet timestep=\"{time:e}\" group=\"\" part=\"0\" file=\"{file}\"/>\n"
            ));
        }
        text.push_str("  </Collection>\n</VTKFile>\n");
        let part = path.with_extension("pvd.part");
        std::fs::write(&part, text)
            .and_then(|()| std::fs::rename(&part, &path))
            .map_err(|source| ExportError::Io { path, source })
    }

    /// Appends the frame's fragments to the fragment CSV (heaviest first).
    fn write_fragments(&mut self, frame: &Frame) -> Result<(), ExportError> {
        let Some(file) = &mut self.fragments else {
            return Ok(());
        };
        let path = self.dir.join(format!("{}.fragments.csv", self.name));
        let mut rows: Vec<_> = frame.fragments.iter().collect();
        crate::fracture::sort_heaviest_first(&mut rows);
        for f in rows {
            writeln!(
                file,
                "{},{:.9e},{}",
                frame.step,
                frame.time,
                crate::fracture::csv_row(f)
            )
            .map_err(|source| ExportError::Io {
                path: path.clone(),
                source,
            })?;
        }
        file.flush()
            .map_err(|source| ExportError::Io { path, source })
    }
}

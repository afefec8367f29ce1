//! VTK XML files that ParaView and VTK's own readers open: image data (`.vti`) for the fields,
//! poly data (`.vtp`) for the disks, and the `.pvd` collection that makes them one time series.
//!
//! Written by hand rather than with `vtkio` (0.6, 2021; its XML writer has no compressed
//! appended data and would bring an older `quick-xml` and `nom`): the format needs a few lines of
//! XML and one binary section. Arrays go to an appended raw section, each compressed in blocks
//! of 1 MiB with a 64-bit header (`header_type="UInt64"`), in the layout of VTK's
//! `vtkLZMADataCompressor` (an xz stream per block; VTK 8.2 and ParaView 5.6 on read it). LZMA,
//! because the fields' float noise defeats zlib: a frame of the default grid takes 0.68 MB with
//! LZMA at preset 0 against 0.84 MB with zlib, and the same time as zlib at level 9. Each dataset
//! carries its physical time as the `TIME` field data that ParaView reads.

use std::io::Write;
use std::path::Path;

use anyhow::{Context, Result};
/// Uncompressed bytes per compressed block.
const BLOCK: usize = 1 << 20;

/// LZMA preset: the fastest; higher presets gain 5% at three times the time.
const PRESET: u32 = 0;

/// The element type of a data array.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scalar {
    /// 32-bit float.
    Float32,
    /// 64-bit float.
    Float64,
    /// 32-bit signed integer.
    Int32,
}

impl Scalar {
    fn name(self) -> &'static str {
        match self {
            Scalar::Float32 => "Float32",
            Scalar::Float64 => "Float64",
            Scalar::Int32 => "Int32",
        }
    }
}

/// One data array of a dataset: its XML element and its bytes in the appended section.
struct Array {
    name: String,
    scalar: Scalar,
    components: usize,
    offset: usize,
}

/// The appended section of one file: arrays compressed one after the other.
#[derive(Default)]
pub struct Appended {
    bytes: Vec<u8>,
    arrays: Vec<Array>,
}

impl Appended {
    /// Compresses `raw` (little-endian values) as one array; returns its index.
    fn push(&mut self, name: &str, scalar: Scalar, components: usize, raw: &[u8]) -> usize {
        let offset = self.bytes.len();
        let blocks: Vec<Vec<u8>> = raw
            .chunks(BLOCK)
            .map(|chunk| {
                let mut z = liblzma::write::XzEncoder::new(Vec::new(), PRESET);
                z.write_all(chunk).expect("writing to a Vec");
                z.finish().expect("writing to a Vec")
            })
            .collect();
        let mut header = vec![
            blocks.len() as u64,
            BLOCK as u64,
            (raw.len() % BLOCK) as u64,
        ];
        header.extend(blocks.iter().map(|b| b.len() as u64));
        for h in header {
            self.bytes.extend_from_slice(&h.to_le_bytes());
        }
        for b in blocks {
            self.bytes.extend_from_slice(&b);
        }
        self.arrays.push(Array {
            name: name.into(),
            scalar,
            components,
            offset,
        });
        self.arrays.len() - 1
    }

    /// An array of 32-bit floats with `components` values per tuple.
    pub fn f32(&mut self, name: &str, components: usize, values: &[f32]) -> usize {
        let raw: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.push(name, Scalar::Float32, components, &raw)
    }

    /// An array of 64-bit floats with `components` values per tuple.
    pub fn f64(&mut self, name: &str, components: usize, values: &[f64]) -> usize {
        let raw: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.push(name, Scalar::Float64, components, &raw)
    }

    /// An array of 32-bit integers with one value per tuple.
    pub fn i32(&mut self, name: &str, values: &[i32]) -> usize {
        let raw: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.push(name, Scalar::Int32, 1, &raw)
    }

    /// The `<DataArray>` element of array `index`.
    fn element(&self, index: usize) -> String {
        let a = &self.arrays[index];
        format!(
            "<DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"appended\" offset=\"{}\"/>",
            a.scalar.name(),
            a.name,
            a.components,
            a.offset
        )
    }

    /// The `<DataArray>` elements of `indices`, one per line.
    fn elements(&self, indices: &[usize]) -> String {
        indices.iter().map(|&i| self.element(i) + "\n").collect()
    }
}

/// The `TIME` field data ParaView takes a dataset's time from (s).
fn time_field(time: f64) -> String {
    format!(
        "<FieldData>\n<DataArray type=\"Float64\" Name=\"TIME\" NumberOfTuples=\"1\" format=\"ascii\">{time:e}</DataArray>\n</FieldData>\n"
    )
}

const PROLOGUE: &str = "<?xml version=\"1.0\"?>\n";

fn file_element(kind: &str) -> String {
    format!(
        "<VTKFile type=\"{kind}\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\" compressor=\"vtkLZMADataCompressor\">\n"
    )
}

fn finish(path: &Path, mut xml: String, appended: &Appended) -> Result<()> {
    xml.push_str("<AppendedData encoding=\"raw\">\n_");
    let mut bytes = xml.into_bytes();
    bytes.extend_from_slice(&appended.bytes);
    bytes.extend_from_slice(b"\n</AppendedData>\n</VTKFile>\n");
    std::fs::write(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}

/// A 2D image: `nx` x `ny` points at spacing `dx` from `origin` (m).
pub struct Image {
    /// Points along x and y.
    pub size: (usize, usize),
    /// Position of the first point (m).
    pub origin: [f64; 2],
    /// Point spacing (m).
    pub spacing: f64,
}

/// Writes image data with the point arrays `point_arrays` of `appended` at physical `time`.
pub fn write_image(
    path: &Path,
    image: &Image,
    time: f64,
    appended: &Appended,
    point_arrays: &[usize],
) -> Result<()> {
    let (nx, ny) = image.size;
    let extent = format!("0 {} 0 {} 0 0", nx.saturating_sub(1), ny.saturating_sub(1));
    let mut xml = String::from(PROLOGUE);
    xml += &file_element("ImageData");
    xml += &format!(
        "<ImageData WholeExtent=\"{extent}\" Origin=\"{:e} {:e} 0\" Spacing=\"{:e} {:e} {:e}\">\n",
        image.origin[0], image.origin[1], image.spacing, image.spacing, image.spacing
    );
    xml += &time_field(time);
    xml += &format!("<Piece Extent=\"{extent}\">\n<PointData>\n");
    xml += &appended.elements(point_arrays);
    xml += "</PointData>\n<CellData>\n</CellData>\n</Piece>\n</ImageData>\n";
    finish(path, xml, appended)
}

/// Closed polygons, one cell per polygon, with cell arrays.
pub struct Polygons {
    /// Every vertex (m), polygon after polygon.
    pub points: Vec<[f64; 3]>,
    /// Vertices per polygon.
    pub sides: Vec<usize>,
}

/// Writes poly data holding `polygons`, with the cell arrays `cell_arrays` of `appended` (their
/// tuples one per polygon), at physical `time`.
pub fn write_polygons(
    path: &Path,
    polygons: &Polygons,
    time: f64,
    mut appended: Appended,
    cell_arrays: &[usize],
) -> Result<()> {
    let flat: Vec<f64> = polygons.points.iter().flatten().copied().collect();
    let points = appended.f64("Points", 3, &flat);
    let connectivity: Vec<i32> = (0..polygons.points.len() as i32).collect();
    let offsets: Vec<i32> = polygons
        .sides
        .iter()
        .scan(0i32, |end, &s| {
            *end += s as i32;
            Some(*end)
        })
        .collect();
    let connectivity = appended.i32("connectivity", &connectivity);
    let offsets = appended.i32("offsets", &offsets);
    let mut xml = String::from(PROLOGUE);
    xml += &file_element("PolyData");
    xml += "<PolyData>\n";
    xml += &time_field(time);
    xml += &format!(
        "<Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{}\">\n",
        polygons.points.len(),
        polygons.sides.len()
    );
    xml += "<Points>\n";
    xml += &appended.elements(&[points]);
    xml += "</Points>\n<CellData>\n";
    xml += &appended.elements(cell_arrays);
    xml += "</CellData>\n<Polys>\n";
    xml += &appended.elements(&[connectivity, offsets]);
    xml += "</Polys>\n</Piece>\n</PolyData>\n";
    finish(path, xml, &appended)
}

/// One dataset of a `.pvd` collection: its time (s), part number, and file relative to the
/// collection.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Physical time (s).
    pub time: f64,
    /// Part (0: the field, 1: the disks).
    pub part: usize,
    /// File name, relative to the `.pvd`.
    pub file: String,
}

/// Writes the `.pvd` collection of `entries` (ParaView opens it as one time series).
pub fn write_collection(path: &Path, entries: &[Entry]) -> Result<()> {
    let mut xml = String::from(PROLOGUE);
    xml +=
        "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>\n";
    for e in entries {
        xml += &format!(
            "<DataSet timestep=\"{:e}\" group=\"\" part=\"{}\" file=\"{}\"/>\n",
            e.time, e.part, e.file
        );
    }
    xml += "</Collection>\n</VTKFile>\n";
    std::fs::write(path, xml).with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use liblzma::read::XzDecoder;
    use std::io::Read;

    /// Reads array `offset` of an appended section back (the layout VTK's reader expects).
    fn read_back(section: &[u8], offset: usize) -> Vec<u8> {
        let word = |i: usize| {
            let at = offset + 8 * i;
            u64::from_le_bytes(section[at..at + 8].try_into().unwrap()) as usize
        };
        let (blocks, block, last) = (word(0), word(1), word(2));
        let mut at = offset + 8 * (3 + blocks);
        let mut out = Vec::new();
        for b in 0..blocks {
            let size = word(3 + b);
            let mut raw = Vec::new();
            XzDecoder::new(&section[at..at + size])
                .read_to_end(&mut raw)
                .unwrap();
            let expected = if b + 1 == blocks && last > 0 {
                last
            } else {
                block
            };
            assert_eq!(raw.len(), expected);
            out.extend(raw);
            at += size;
        }
        out
    }

    #[test]
    fn arrays_round_trip_through_compressed_blocks() {
        let mut a = Appended::default();
        let small: Vec<f32> = (0..10).map(|i| i as f32 * 0.5).collect();
        // 3 full blocks and a partial one.
        let large: Vec<f64> = (0..(3 * BLOCK / 8 + 7)).map(|i| (i as f64).sin()).collect();
        let s = a.f32("small", 1, &small);
        let l = a.f64("large", 3, &large);
        let back: Vec<f32> = read_back(&a.bytes, a.arrays[s].offset)
            .chunks(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(back, small);
        let back: Vec<f64> = read_back(&a.bytes, a.arrays[l].offset)
            .chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(back, large);
        assert!(a.element(l).contains("NumberOfComponents=\"3\""));
    }

    #[test]
    fn a_collection_lists_every_dataset_with_its_time_and_part() {
        let dir = std::env::temp_dir().join(format!("conduit-pvd-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("m.pvd");
        let entries = [
            Entry {
                time: 0.0,
                part: 0,
                file: "m_0.vti".into(),
            },
            Entry {
                time: 0.25,
                part: 1,
                file: "m_disks_1.vtp".into(),
            },
        ];
        write_collection(&path, &entries).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("timestep=\"0e0\" group=\"\" part=\"0\" file=\"m_0.vti\""));
        assert!(text.contains("timestep=\"2.5e-1\" group=\"\" part=\"1\" file=\"m_disks_1.vtp\""));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

//! VTK XML files that ParaView and VTK's own readers open: image data (`.vti`) for the fields
//! (a parallel image, `.pvti`, where each rank writes a piece), poly data (`.vtp`) for the disks,
//! and the `.pvd` collection that makes them one time series.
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
    info: ArrayInfo,
    offset: usize,
}

/// What a data array holds: its name, element type and components per tuple (what a parallel
/// file lists of its pieces' arrays).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ArrayInfo {
    /// The array's name.
    pub name: String,
    /// Its element type.
    pub scalar: Scalar,
    /// Values per tuple.
    pub components: usize,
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
            info: ArrayInfo {
                name: name.into(),
                scalar,
                components,
            },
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
            a.info.scalar.name(),
            a.info.name,
            a.info.components,
            a.offset
        )
    }

    /// What arrays `indices` hold, in that order.
    pub fn infos(&self, indices: &[usize]) -> Vec<ArrayInfo> {
        indices
            .iter()
            .map(|&i| self.arrays[i].info.clone())
            .collect()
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

/// A 2D image, or a piece of one: `nx` x `ny` points at spacing `dx`, the first one the point
/// `start` of the whole image, which starts at `origin` (m).
pub struct Image {
    /// Points along x and y.
    pub size: (usize, usize),
    /// Indices of the first point in the whole image ((0, 0) for a whole image).
    pub start: (usize, usize),
    /// Position of the whole image's first point (m).
    pub origin: [f64; 2],
    /// Point spacing (m).
    pub spacing: f64,
}

impl Image {
    /// VTK's extent: the first and last point index along x, y and z.
    fn extent(&self) -> String {
        let ((nx, ny), (sx, sy)) = (self.size, self.start);
        let last = |start: usize, n: usize| (start + n).saturating_sub(1);
        format!("{sx} {} {sy} {} 0 0", last(sx, nx), last(sy, ny))
    }

    /// The `Origin` and `Spacing` attributes.
    fn placement(&self) -> String {
        format!(
            "Origin=\"{:e} {:e} 0\" Spacing=\"{:e} {:e} {:e}\"",
            self.origin[0], self.origin[1], self.spacing, self.spacing, self.spacing
        )
    }
}

/// Writes image data (a whole image or a piece of one) with the point arrays `point_arrays` of
/// `appended` at physical `time`.
pub fn write_image(
    path: &Path,
    image: &Image,
    time: f64,
    appended: &Appended,
    point_arrays: &[usize],
) -> Result<()> {
    // A piece's file is an image of its own: its whole extent is its piece's.
    let extent = image.extent();
    let mut xml = String::from(PROLOGUE);
    xml += &file_element("ImageData");
    xml += &format!(
        "<ImageData WholeExtent=\"{extent}\" {}>\n",
        image.placement()
    );
    xml += &time_field(time);
    xml += &format!("<Piece Extent=\"{extent}\">\n<PointData>\n");
    xml += &appended.elements(point_arrays);
    xml += "</PointData>\n<CellData>\n</CellData>\n</Piece>\n</ImageData>\n";
    finish(path, xml, appended)
}

/// Writes a parallel image (`.pvti`): the whole image `whole`, whose point arrays `arrays` its
/// `pieces` hold, each a piece's image and its file relative to the `.pvti`. VTK's parallel
/// readers (and ParaView) assemble the pieces into the whole image.
pub fn write_parallel_image(
    path: &Path,
    whole: &Image,
    arrays: &[ArrayInfo],
    pieces: &[(Image, String)],
) -> Result<()> {
    let mut xml = String::from(PROLOGUE);
    xml += "<VTKFile type=\"PImageData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n";
    xml += &format!(
        "<PImageData WholeExtent=\"{}\" GhostLevel=\"0\" {}>\n<PPointData>\n",
        whole.extent(),
        whole.placement()
    );
    for a in arrays {
        xml += &format!(
            "<PDataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\"/>\n",
            a.scalar.name(),
            a.name,
            a.components
        );
    }
    xml += "</PPointData>\n";
    for (image, file) in pieces {
        xml += &format!("<Piece Extent=\"{}\" Source=\"{file}\"/>\n", image.extent());
    }
    xml += "</PImageData>\n</VTKFile>\n";
    std::fs::write(path, xml).with_context(|| format!("cannot write {}", path.display()))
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

/// An image file as [`read_image`] reads it back: its extent and its point arrays.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageFile {
    /// The piece's extent: first and last point index along x, y and z.
    pub extent: [usize; 6],
    /// Each point array: what it holds and its values' little-endian bytes.
    pub arrays: Vec<(ArrayInfo, Vec<u8>)>,
}

/// Reads back an image file (`.vti`) that [`write_image`] wrote: the extent of its piece and
/// its arrays, decompressed. Not a general VTK reader: it knows this module's layout only.
pub fn read_image(path: &Path) -> Result<ImageFile> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let marker = b"<AppendedData encoding=\"raw\">\n_";
    let at = bytes
        .windows(marker.len())
        .position(|w| w == marker)
        .with_context(|| format!("{}: no appended data", path.display()))?;
    let xml = std::str::from_utf8(&bytes[..at])
        .with_context(|| format!("{}: the XML is not UTF-8", path.display()))?;
    let section = &bytes[at + marker.len()..];
    let attribute = |element: &str, name: &str| -> Option<String> {
        let start = element.find(&format!(" {name}=\""))? + name.len() + 3;
        let len = element[start..].find('"')?;
        Some(element[start..start + len].to_string())
    };
    let bad = |what: &str| anyhow::anyhow!("{}: {what}", path.display());
    let piece = xml
        .split("<Piece ")
        .nth(1)
        .ok_or_else(|| bad("no <Piece>"))?;
    let extent: Vec<usize> = attribute(&format!(" {piece}"), "Extent")
        .ok_or_else(|| bad("no piece extent"))?
        .split_whitespace()
        .map(str::parse)
        .collect::<Result<_, _>>()
        .map_err(|_| bad("an extent that is not six whole numbers"))?;
    let extent: [usize; 6] = extent
        .try_into()
        .map_err(|_| bad("an extent that is not six whole numbers"))?;
    let mut arrays = Vec::new();
    for element in xml.split("<DataArray ").skip(1) {
        let element = format!(" {}", element.split("/>").next().unwrap_or_default());
        let Some(offset) = attribute(&element, "offset") else {
            continue; // the ASCII `TIME` field data
        };
        let scalar = match attribute(&element, "type").as_deref() {
            Some("Float32") => Scalar::Float32,
            Some("Float64") => Scalar::Float64,
            Some("Int32") => Scalar::Int32,
            _ => return Err(bad("an array of an unknown type")),
        };
        let info = ArrayInfo {
            name: attribute(&element, "Name").ok_or_else(|| bad("an array without a name"))?,
            scalar,
            components: attribute(&element, "NumberOfComponents")
                .and_then(|c| c.parse().ok())
                .ok_or_else(|| bad("an array without its components"))?,
        };
        let offset: usize = offset.parse().map_err(|_| bad("a bad array offset"))?;
        let values = decompress(section, offset).ok_or_else(|| bad("a damaged array"))?;
        arrays.push((info, values));
    }
    Ok(ImageFile { extent, arrays })
}

/// The bytes of the array at `offset` of an appended section: its header (block count, block
/// size, the last block's size, each block's compressed size), then its xz blocks.
fn decompress(section: &[u8], offset: usize) -> Option<Vec<u8>> {
    use std::io::Read;
    let word = |i: usize| -> Option<usize> {
        let at = offset.checked_add(8 * i)?;
        Some(u64::from_le_bytes(section.get(at..at + 8)?.try_into().ok()?) as usize)
    };
    let (blocks, block, last) = (word(0)?, word(1)?, word(2)?);
    let mut at = offset + 8 * (3 + blocks);
    let mut out = Vec::new();
    for b in 0..blocks {
        let size = word(3 + b)?;
        let mut raw = Vec::new();
        liblzma::read::XzDecoder::new(section.get(at..at + size)?)
            .read_to_end(&mut raw)
            .ok()?;
        let expected = if b + 1 == blocks && last > 0 {
            last
        } else {
            block
        };
        if raw.len() != expected {
            return None;
        }
        out.extend(raw);
        at += size;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reads array `offset` of an appended section back (the layout VTK's reader expects).
    fn read_back(section: &[u8], offset: usize) -> Vec<u8> {
        decompress(section, offset).expect("an array this module wrote")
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

    /// A piece is an image of its own whose extent starts where the piece lies in the whole
    /// image; it reads back with that extent and its arrays; the parallel image names each
    /// piece with its extent and lists the arrays the pieces hold.
    #[test]
    fn pieces_read_back_with_their_extent_and_the_parallel_image_names_them() {
        let dir = std::env::temp_dir().join(format!("conduit-pvti-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let piece = |start: usize, size: usize| Image {
            size: (size, 2),
            start: (start, 0),
            origin: [0.5, 0.5],
            spacing: 1.0,
        };
        let mut arrays = Appended::default();
        let density: Vec<f32> = (0..8).map(|i| i as f32 + 0.25).collect();
        let solid: Vec<i32> = (0..8).map(|i| i % 3).collect();
        let ids = [arrays.f32("d", 1, &density), arrays.i32("s", &solid)];
        let path = dir.join("p_1.vti");
        write_image(&path, &piece(3, 4), 0.5, &arrays, &ids).unwrap();
        let back = read_image(&path).unwrap();
        assert_eq!(back.extent, [3, 6, 0, 1, 0, 0]);
        let infos = arrays.infos(&ids);
        assert_eq!(back.arrays.len(), 2);
        assert_eq!(back.arrays[0].0, infos[0]);
        let d: Vec<u8> = density.iter().flat_map(|v| v.to_le_bytes()).collect();
        let s: Vec<u8> = solid.iter().flat_map(|v| v.to_le_bytes()).collect();
        assert_eq!(back.arrays[0].1, d);
        assert_eq!((&back.arrays[1].0, &back.arrays[1].1), (&infos[1], &s));
        let whole = piece(0, 10);
        let pieces = [
            (piece(0, 4), "p_0.vti".to_string()),
            (piece(3, 7), "p_1.vti".into()),
        ];
        let pvti = dir.join("p.pvti");
        write_parallel_image(&pvti, &whole, &infos, &pieces).unwrap();
        let text = std::fs::read_to_string(&pvti).unwrap();
        assert!(text.contains("<PImageData WholeExtent=\"0 9 0 1 0 0\" GhostLevel=\"0\""));
        assert!(text.contains("<Piece Extent=\"0 3 0 1 0 0\" Source=\"p_0.vti\"/>"));
        assert!(text.contains("<Piece Extent=\"3 9 0 1 0 0\" Source=\"p_1.vti\"/>"));
        assert!(
            text.contains("<PDataArray type=\"Float32\" Name=\"d\" NumberOfComponents=\"1\"/>")
        );
        assert!(text.contains("<PDataArray type=\"Int32\" Name=\"s\" NumberOfComponents=\"1\"/>"));
        std::fs::remove_dir_all(&dir).unwrap();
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

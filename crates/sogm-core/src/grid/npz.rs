//! Self-describing `.npz` grid files (a zip of `.npy` arrays, as written by `numpy.savez`).
//!
//! A grid file holds these members, all little-endian and readable with
//! `numpy.load(path, allow_pickle=False)` (nothing is ever pickled):
//!
//! | member | dtype | shape | meaning |
//! |---|---|---|---|
//! | `sogm_format_version` | `<u4` | `()` | [`FORMAT_VERSION`] |
//! | `log_odds` | `<f4` | `(H, W, N)` | the layers' log-odds |
//! | `counts` | `<u4` | `(H, W, N)` | observation counts |
//! | `layer_names` | `<U*` | `(N,)` | layer names |
//! | `clamp` | `<f4` | `(N, 2)` | per-layer `[min, max]` log-odds bounds |
//! | `resolution` | `<f8` | `()` | metres per cell |
//! | `origin` | `<f8` | `(2,)` | world `[x, y]` of cell `(0, 0)`'s corner |
//!
//! Reading checks everything before it allocates: the version (newer files are refused
//! with [`GridError::UnsupportedVersion`]), every dtype and shape, that the header's sizes
//! agree with the bytes stored and with [`MAX_VALUES`](super::MAX_VALUES), and that the
//! log-odds are finite and within their bounds. Members may be stored or deflated.

use super::{GridError, GridGeometry, Layer, SemanticGrid, check_size};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

/// The version of the grid file layout this library writes and the newest it reads.
pub const FORMAT_VERSION: u32 = 1;

const FMT: &str = "npz";

/// An `.npy` array as read: dtype descriptor, shape and raw little-endian bytes.
struct NpyArray {
    descr: String,
    shape: Vec<usize>,
    data: Vec<u8>,
}

fn npy_encode(descr: &str, shape: &[usize], data: &[u8]) -> Vec<u8> {
    let shape_text = match shape.len() {
        0 => String::new(),
        1 => format!("{},", shape[0]),
        _ => shape
            .iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
            .join(", "),
    };
    let mut header =
        format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': ({shape_text}), }}");
    // Magic (6) + version (2) + length (2) + header + '\n' is a multiple of 64.
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + data.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(data);
    out
}

/// Value of `'key': ...` in an npy header dict, up to the next top-level comma or brace.
fn header_field<'a>(header: &'a str, key: &str) -> Result<&'a str, GridError> {
    let pat = format!("'{key}':");
    let start = header
        .find(&pat)
        .ok_or_else(|| GridError::format(FMT, format!("npy header has no {key:?} field")))?
        + pat.len();
    let rest = header[start..].trim_start();
    let end = if rest.starts_with('(') {
        rest.find(')').map(|i| i + 1)
    } else if let Some(q) = rest.strip_prefix('\'') {
        q.find('\'').map(|i| i + 2)
    } else {
        rest.find([',', '}'])
    }
    .ok_or_else(|| GridError::format(FMT, format!("npy header field {key:?} is malformed")))?;
    Ok(rest[..end].trim())
}

fn npy_decode_header(bytes: &[u8]) -> Result<(String, Vec<usize>, usize), GridError> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(GridError::format(FMT, "member is not an .npy array"));
    }
    let (len, offset) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 => {
            if bytes.len() < 12 {
                return Err(GridError::format(FMT, "truncated .npy header"));
            }
            (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            )
        }
        v => return Err(GridError::format(FMT, format!("unknown .npy version {v}"))),
    };
    let header = bytes
        .get(offset..offset + len)
        .ok_or_else(|| GridError::format(FMT, "truncated .npy header"))?;
    let header = std::str::from_utf8(header)
        .map_err(|_| GridError::format(FMT, "npy header is not text"))?;
    let descr = header_field(header, "descr")?
        .trim_matches('\'')
        .to_string();
    if header_field(header, "fortran_order")? != "False" {
        return Err(GridError::format(
            FMT,
            "Fortran-ordered arrays are not supported",
        ));
    }
    let shape_text = header_field(header, "shape")?;
    let inner = shape_text
        .strip_prefix('(')
        .and_then(|s| s.strip_suffix(')'))
        .ok_or_else(|| GridError::format(FMT, "npy shape is not a tuple"))?;
    let shape = inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<usize>()
                .map_err(|_| GridError::format(FMT, format!("bad npy dimension {s:?}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((descr, shape, offset + len))
}

fn itemsize(descr: &str) -> Result<usize, GridError> {
    let size = match descr {
        "<f4" | "<u4" | "<i4" => 4,
        "<f8" | "<u8" | "<i8" => 8,
        "|u1" | "|b1" => 1,
        d if d.starts_with("<U") => d[2..]
            .parse::<usize>()
            .ok()
            .and_then(|chars| chars.checked_mul(4))
            .ok_or_else(|| GridError::format(FMT, format!("bad string dtype {d:?}")))?,
        d => {
            return Err(GridError::format(
                FMT,
                format!("unsupported dtype {d:?} (sogm writes little-endian arrays)"),
            ));
        }
    };
    Ok(size)
}

/// Deflate's largest expansion: one compressed byte never inflates to more than about 1032.
const MAX_DEFLATE_RATIO: u64 = 1032;

fn read_member<R: Read + Seek>(
    archive: &mut zip::ZipArchive<R>,
    archive_len: u64,
    name: &str,
) -> Result<NpyArray, GridError> {
    let file_name = format!("{name}.npy");
    let mut file = archive.by_name(&file_name).map_err(|_| {
        GridError::format(
            FMT,
            format!("missing member {file_name:?} (is this a sogm grid file?)"),
        )
    })?;
    let total = file.size();
    // The sizes in a zip's directory are claims: before anything is allocated for them,
    // they must fit the bytes the archive really has (a 2 KB file must not make us zero
    // gigabytes only to find it truncated).
    let compressed = file.compressed_size();
    let most = match file.compression() {
        zip::CompressionMethod::Stored => compressed,
        _ => compressed
            .saturating_mul(MAX_DEFLATE_RATIO)
            .saturating_add(1024),
    };
    if compressed > archive_len || total > most {
        return Err(GridError::format(
            FMT,
            format!(
                "{file_name} claims {total} bytes from {compressed} stored bytes in an archive \
                 of {archive_len}: the file is corrupt"
            ),
        ));
    }
    // Headers are small; read a generous prefix first.
    let mut head = vec![0u8; total.min(4096) as usize];
    file.read_exact(&mut head)
        .map_err(|e| GridError::format(FMT, format!("{file_name}: {e}")))?;
    let (descr, shape, data_offset) = npy_decode_header(&head)?;
    let n: u128 = shape.iter().map(|&s| s as u128).product();
    if n > super::MAX_VALUES as u128 {
        return Err(GridError::TooLarge {
            values: n,
            limit: super::MAX_VALUES,
        });
    }
    let nbytes = (n as usize).saturating_mul(itemsize(&descr)?);
    if data_offset.saturating_add(nbytes) as u64 != total {
        return Err(GridError::format(
            FMT,
            format!(
                "{file_name} holds {} data bytes, but its header {shape:?} {descr} needs {nbytes}",
                total as i128 - data_offset as i128
            ),
        ));
    }
    let mut data = Vec::new();
    data.try_reserve_exact(nbytes)
        .map_err(|_| GridError::TooLarge {
            values: n,
            limit: super::MAX_VALUES,
        })?;
    data.extend_from_slice(&head[data_offset.min(head.len())..]);
    data.resize(nbytes, 0);
    let already = head.len().saturating_sub(data_offset);
    file.read_exact(&mut data[already..])
        .map_err(|e| GridError::format(FMT, format!("{file_name} is truncated: {e}")))?;
    Ok(NpyArray { descr, shape, data })
}

fn expect(array: &NpyArray, name: &str, descr: &str, shape: &[usize]) -> Result<(), GridError> {
    if array.descr != descr || array.shape != shape {
        return Err(GridError::format(
            FMT,
            format!(
                "{name} must be {descr} of shape {shape:?}, found {} of shape {:?}",
                array.descr, array.shape
            ),
        ));
    }
    Ok(())
}

fn f32s(data: &[u8]) -> Vec<f32> {
    data.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

fn u32s(data: &[u8]) -> Vec<u32> {
    data.chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

fn f64s(data: &[u8]) -> Vec<f64> {
    data.chunks_exact(8)
        .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
        .collect()
}

fn utf32_strings(array: &NpyArray) -> Result<Vec<String>, GridError> {
    let width = itemsize(&array.descr)?;
    if width == 0 {
        return Ok(vec![
            String::new();
            array.shape.first().copied().unwrap_or(0)
        ]);
    }
    array
        .data
        .chunks_exact(width)
        .map(|item| {
            item.chunks_exact(4)
                .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .take_while(|&u| u != 0)
                .map(|u| {
                    char::from_u32(u)
                        .ok_or_else(|| GridError::format(FMT, "layer name is not valid text"))
                })
                .collect()
        })
        .collect()
}

impl SemanticGrid {
    /// Writes the grid as an `.npz` archive (see the [module docs](self)).
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let mut grid = SemanticGrid::with_layer_names(GridGeometry::new(3, 2, 0.1, [1.0, 2.0])?, &["obstacle"])?;
    /// grid.add_log_odds(2, 1, 0, 0.85)?;
    /// let mut bytes = std::io::Cursor::new(Vec::new());
    /// grid.write_npz(&mut bytes)?;
    /// bytes.set_position(0);
    /// assert_eq!(SemanticGrid::read_npz(bytes)?, grid);
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn write_npz<W: Write + Seek>(&self, writer: W) -> Result<(), GridError> {
        let [h, w, n] = self.shape();
        let le_f32 = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let name_width = self
            .layers
            .iter()
            .map(|l| l.name.chars().count())
            .max()
            .unwrap_or(1)
            .max(1);
        let mut names = Vec::with_capacity(n * name_width * 4);
        for l in &self.layers {
            let mut chars: Vec<u32> = l.name.chars().map(|c| c as u32).collect();
            chars.resize(name_width, 0);
            names.extend(chars.iter().flat_map(|c| c.to_le_bytes()));
        }
        let clamp: Vec<f32> = self
            .layers
            .iter()
            .flat_map(|l| [l.clamp_min, l.clamp_max])
            .collect();
        let g = &self.geometry;
        let members: Vec<(&str, Vec<u8>)> = vec![
            (
                "sogm_format_version",
                npy_encode("<u4", &[], &FORMAT_VERSION.to_le_bytes()),
            ),
            (
                "log_odds",
                npy_encode("<f4", &[h, w, n], &le_f32(&self.log_odds)),
            ),
            (
                "counts",
                npy_encode(
                    "<u4",
                    &[h, w, n],
                    &self
                        .counts
                        .iter()
                        .flat_map(|x| x.to_le_bytes())
                        .collect::<Vec<u8>>(),
                ),
            ),
            (
                "layer_names",
                npy_encode(&format!("<U{name_width}"), &[n], &names),
            ),
            ("clamp", npy_encode("<f4", &[n, 2], &le_f32(&clamp))),
            (
                "resolution",
                npy_encode("<f8", &[], &g.resolution.to_le_bytes()),
            ),
            (
                "origin",
                npy_encode(
                    "<f8",
                    &[2],
                    &[g.origin[0].to_le_bytes(), g.origin[1].to_le_bytes()].concat(),
                ),
            ),
        ];
        let mut zip = zip::ZipWriter::new(writer);
        let io = |e: zip::result::ZipError| GridError::format(FMT, format!("cannot write: {e}"));
        for (name, bytes) in members {
            let options = zip::write::SimpleFileOptions::default()
                .compression_method(zip::CompressionMethod::Stored)
                .large_file(bytes.len() as u64 >= u32::MAX as u64);
            zip.start_file(format!("{name}.npy"), options).map_err(io)?;
            zip.write_all(&bytes)
                .map_err(|e| GridError::format(FMT, format!("cannot write: {e}")))?;
        }
        zip.finish().map_err(io)?;
        Ok(())
    }

    /// Reads a grid written by [`write_npz`](Self::write_npz) (or by `numpy.savez` with the
    /// same members), checking everything (see the [module docs](self)).
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let g = SemanticGrid::with_layer_names(GridGeometry::new(2, 2, 0.1, [0.0, 0.0])?, &["a"])?;
    /// let mut bytes = std::io::Cursor::new(Vec::new());
    /// g.write_npz(&mut bytes)?;
    /// assert_eq!(SemanticGrid::read_npz(std::io::Cursor::new(bytes.get_ref().clone()))?, g);
    /// // anything else is refused with a clear error, not a panic
    /// assert!(SemanticGrid::read_npz(std::io::Cursor::new(b"not a zip".to_vec())).is_err());
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn read_npz<R: Read + Seek>(mut reader: R) -> Result<SemanticGrid, GridError> {
        let io = |e: std::io::Error| GridError::format(FMT, format!("cannot read: {e}"));
        let here = reader.stream_position().map_err(io)?;
        let archive_len = reader.seek(SeekFrom::End(0)).map_err(io)?;
        reader.seek(SeekFrom::Start(here)).map_err(io)?;
        let mut archive = zip::ZipArchive::new(reader)
            .map_err(|e| GridError::format(FMT, format!("not a zip archive: {e}")))?;
        let version = read_member(&mut archive, archive_len, "sogm_format_version")?;
        expect(&version, "sogm_format_version", "<u4", &[])?;
        let found = u32s(&version.data)[0];
        if found > FORMAT_VERSION || found == 0 {
            return Err(GridError::UnsupportedVersion {
                format: FMT,
                found: found as u64,
                supported: FORMAT_VERSION as u64,
            });
        }
        let names = read_member(&mut archive, archive_len, "layer_names")?;
        if !(names.descr.starts_with("<U") && names.shape.len() == 1) {
            return Err(GridError::format(
                FMT,
                format!(
                    "layer_names must be a 1-D unicode array, found {} of shape {:?}",
                    names.descr, names.shape
                ),
            ));
        }
        let names = utf32_strings(&names)?;
        let n = names.len();
        let clamp = read_member(&mut archive, archive_len, "clamp")?;
        expect(&clamp, "clamp", "<f4", &[n, 2])?;
        let clamp = f32s(&clamp.data);
        let resolution = read_member(&mut archive, archive_len, "resolution")?;
        expect(&resolution, "resolution", "<f8", &[])?;
        let origin = read_member(&mut archive, archive_len, "origin")?;
        expect(&origin, "origin", "<f8", &[2])?;
        let origin = f64s(&origin.data);
        let log_odds = read_member(&mut archive, archive_len, "log_odds")?;
        let [h, w] = match log_odds.shape[..] {
            [h, w, nn] if nn == n => [h, w],
            _ => {
                return Err(GridError::format(
                    FMT,
                    format!(
                        "log_odds must have shape (H, W, {n}) for {n} layer names, found {:?}",
                        log_odds.shape
                    ),
                ));
            }
        };
        expect(&log_odds, "log_odds", "<f4", &[h, w, n])?;
        check_size(w as u64, h as u64, n as u64)?;
        let counts = read_member(&mut archive, archive_len, "counts")?;
        expect(&counts, "counts", "<u4", &[h, w, n])?;
        let geometry = GridGeometry::new(w, h, f64s(&resolution.data)[0], [origin[0], origin[1]])?;
        let layers = names
            .into_iter()
            .enumerate()
            .map(|(k, name)| Layer::with_clamp(name, clamp[2 * k], clamp[2 * k + 1]))
            .collect();
        SemanticGrid::from_parts(geometry, layers, f32s(&log_odds.data), u32s(&counts.data))
    }

    /// Writes the grid to an `.npz` file at `path` (what `sogm.SemanticGrid.load` and
    /// `numpy.load` read).
    ///
    /// # Errors
    /// I/O errors naming the file.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(5, 4, 0.01, [0.2, -0.1])?, &["anomaly", "obstacle"])?;
    /// g.add_log_odds(3, 2, 1, 0.85)?;
    /// let path = std::env::temp_dir().join(format!("sogm-doc-grid-{}.npz", std::process::id()));
    /// g.save_npz(&path)?;
    /// assert_eq!(SemanticGrid::load_npz(&path)?, g); // log-odds read back to the same bits
    /// # std::fs::remove_file(&path).ok();
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn save_npz(&self, path: impl AsRef<Path>) -> Result<(), GridError> {
        let path = path.as_ref();
        let file = std::fs::File::create(path).map_err(|e| GridError::io(path, e))?;
        self.write_npz(std::io::BufWriter::new(file))
    }

    /// Reads a grid from an `.npz` file at `path` (see [`save_npz`](Self::save_npz) for an
    /// example), checking every invariant of the grid.
    ///
    /// # Errors
    /// I/O errors naming the file, a malformed archive or array, and the errors of
    /// [`SemanticGrid::from_parts`].
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::SemanticGrid;
    /// let missing = std::env::temp_dir().join("sogm-doc-no-such-grid.npz");
    /// let err = SemanticGrid::load_npz(&missing).unwrap_err();
    /// assert!(err.to_string().contains("sogm-doc-no-such-grid.npz")); // the error names the file
    /// ```
    pub fn load_npz(path: impl AsRef<Path>) -> Result<SemanticGrid, GridError> {
        let path = path.as_ref();
        let file = std::fs::File::open(path).map_err(|e| GridError::io(path, e))?;
        Self::read_npz(std::io::BufReader::new(file))
    }
}

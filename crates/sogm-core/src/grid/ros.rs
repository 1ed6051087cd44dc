//! ROS map formats: `nav_msgs/OccupancyGrid` data and the `map_server` PGM + YAML pair.
//!
//! **OccupancyGrid.** [`SemanticGrid::occupancy_grid_data`] gives one layer as the
//! message's `int8[] data`: row-major starting with cell `(0, 0)` at the map origin, `-1`
//! for a cell never observed, otherwise `round(100 p)` in `0..=100`. The message's `info`
//! is the grid's geometry (width, height, resolution, origin with yaw 0).
//!
//! **map_server.** [`SemanticGrid::save_map_server`] writes a layer as `map_saver` does:
//! an 8-bit binary PGM (`P5`) whose first image row is the map's *top* row (the largest
//! `y`; rows are flipped), and a YAML file with `image`, `mode`, `resolution`,
//! `origin: [x, y, yaw]`, `negate`, `occupied_thresh`, `free_thresh`.
//!
//! - `trinary` (default): occupancy `v >= 100 occupied_thresh` → 0 (black), observed
//!   `v <= 100 free_thresh` → 254 (white), anything else (unknown or in between) → 205.
//! - `scale`: observed cells → `round(255 (1 - p))`, unknown → 205.
//!
//! [`load_map_server`] reads the pair back with `map_server`'s rule: with
//! `c` the pixel value (`255 - c` when `negate`), `p = (255 - c) / 255`; `p > occupied_thresh`
//! → 100, `p < free_thresh` → 0, otherwise `-1` in `trinary` mode and
//! `1 + 98 (p - free_thresh) / (occupied_thresh - free_thresh)` in `scale` mode; `raw`
//! mode takes `c` itself as the occupancy (values above 100 read as unknown). A PGM has
//! no alpha channel, so in `scale` mode an unknown cell (205) reads back as almost free,
//! exactly as in `map_server`. The result becomes a layer's prior with
//! [`SemanticGrid::set_occupancy_prior`]. Rotated maps (yaw ≠ 0) are refused.
//!
//! Only the flat `key: value` YAML that `map_server` reads is parsed (comments allowed);
//! unknown keys are ignored as `map_server` does.

use super::{GridError, GridGeometry, SemanticGrid, check_size};
use crate::logodds;
use std::path::{Path, PathBuf};

/// How `map_server` turns pixel values into occupancy.
///
/// # Example
/// ```
/// use sogm_core::grid::ros::MapMode;
/// assert_eq!(MapMode::parse("scale")?, MapMode::Scale);
/// assert_eq!(MapMode::Trinary.as_str(), "trinary");
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapMode {
    /// Occupied, free or unknown.
    Trinary,
    /// Occupied, free, or a value in between.
    Scale,
    /// The pixel value is the occupancy.
    Raw,
}

impl MapMode {
    /// The YAML spelling.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::ros::MapMode;
    /// for mode in [MapMode::Trinary, MapMode::Scale, MapMode::Raw] {
    ///     assert_eq!(MapMode::parse(mode.as_str())?, mode);
    /// }
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn as_str(&self) -> &'static str {
        match self {
            MapMode::Trinary => "trinary",
            MapMode::Scale => "scale",
            MapMode::Raw => "raw",
        }
    }

    /// Parses the YAML spelling.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::ros::MapMode;
    /// assert_eq!(MapMode::parse("raw")?, MapMode::Raw);
    /// let err = MapMode::parse("Raw").unwrap_err(); // spelled as in the YAML only
    /// assert!(err.to_string().contains("trinary, scale, raw"));
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn parse(text: &str) -> Result<Self, GridError> {
        match text {
            "trinary" => Ok(MapMode::Trinary),
            "scale" => Ok(MapMode::Scale),
            "raw" => Ok(MapMode::Raw),
            other => Err(GridError::InvalidArgument {
                argument: "mode",
                expected: "one of trinary, scale, raw".into(),
                got: format!("{other:?}"),
            }),
        }
    }
}

/// The fields of a `map_server` YAML file.
///
/// # Example
/// ```
/// use sogm_core::grid::ros::{MapMode, MapServerYaml};
/// let y = MapServerYaml {
///     image: "map.pgm".into(),
///     resolution: 0.05,
///     origin: [-10.0, -10.0, 0.0],
///     negate: false,
///     occupied_thresh: 0.65,
///     free_thresh: 0.196,
///     mode: MapMode::Trinary,
/// };
/// assert_eq!(MapServerYaml::parse(&y.to_yaml())?, y);
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MapServerYaml {
    /// Path of the image, relative to the YAML file unless absolute.
    pub image: String,
    /// Metres per pixel.
    pub resolution: f64,
    /// World pose `[x, y, yaw]` of the lower-left pixel.
    pub origin: [f64; 3],
    /// Whether white means occupied.
    pub negate: bool,
    /// Occupancy probability above which a pixel is occupied.
    pub occupied_thresh: f64,
    /// Occupancy probability below which a pixel is free.
    pub free_thresh: f64,
    /// Interpretation of pixel values.
    pub mode: MapMode,
}

impl MapServerYaml {
    /// The YAML text, one `key: value` per line (floats printed so they read back
    /// exactly).
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::ros::{MapMode, MapServerYaml};
    /// let y = MapServerYaml {
    ///     image: "map.pgm".into(),
    ///     resolution: 0.1,
    ///     origin: [0.3, -1.0, 0.0],
    ///     negate: true,
    ///     occupied_thresh: 0.65,
    ///     free_thresh: 0.196,
    ///     mode: MapMode::Scale,
    /// };
    /// let text = y.to_yaml();
    /// assert!(text.starts_with("image: map.pgm\nmode: scale\nresolution: 0.1\n"));
    /// assert!(text.contains("origin: [0.3, -1.0, 0.0]\nnegate: 1\n"));
    /// assert_eq!(MapServerYaml::parse(&text)?, y); // reads back exactly
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn to_yaml(&self) -> String {
        format!(
            "image: {}\nmode: {}\nresolution: {:?}\norigin: [{:?}, {:?}, {:?}]\nnegate: {}\noccupied_thresh: {:?}\nfree_thresh: {:?}\n",
            self.image,
            self.mode.as_str(),
            self.resolution,
            self.origin[0],
            self.origin[1],
            self.origin[2],
            u8::from(self.negate),
            self.occupied_thresh,
            self.free_thresh
        )
    }

    /// Parses `map_server` YAML.
    ///
    /// # Errors
    /// [`GridError::Format`] for a missing or malformed required key (`image`,
    /// `resolution`, `origin`, `negate`, `occupied_thresh`, `free_thresh`) or thresholds
    /// outside `0 <= free < occupied <= 1`.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::ros::{MapMode, MapServerYaml};
    /// let y = MapServerYaml::parse("image: m.pgm\nresolution: 0.05\norigin: [-1.0, 2, 0.0]\n\
    ///     negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196 # map_saver's value\n")?;
    /// assert_eq!((y.origin, y.mode), ([-1.0, 2.0, 0.0], MapMode::Trinary));
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn parse(text: &str) -> Result<Self, GridError> {
        const F: &str = "map_server YAML";
        let mut fields = std::collections::HashMap::new();
        for line in text.lines() {
            let line = strip_comment(line).trim();
            if line.is_empty() || line == "---" {
                continue;
            }
            let (key, value) = line.split_once(':').ok_or_else(|| {
                GridError::format(F, format!("line {line:?} is not `key: value`"))
            })?;
            fields.insert(key.trim().to_string(), unquote(value.trim()).to_string());
        }
        let get = |key: &str| {
            fields
                .get(key)
                .map(String::as_str)
                .ok_or_else(|| GridError::format(F, format!("missing required key {key:?}")))
        };
        let number = |key: &str| -> Result<f64, GridError> {
            let v = get(key)?;
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| GridError::format(F, format!("{key} must be a number, got {v:?}")))
        };
        let origin_text = get("origin")?;
        let origin: Vec<f64> = origin_text
            .strip_prefix('[')
            .and_then(|s| s.strip_suffix(']'))
            .map(|s| s.split(',').map(|v| v.trim().parse::<f64>()).collect())
            .and_then(Result::ok)
            .filter(|v: &Vec<f64>| v.len() == 3 && v.iter().all(|x| x.is_finite()))
            .ok_or_else(|| {
                GridError::format(
                    F,
                    format!("origin must be [x, y, yaw], got {origin_text:?}"),
                )
            })?;
        let negate = match get("negate")? {
            "0" | "false" | "False" => false,
            "1" | "true" | "True" => true,
            other => {
                return Err(GridError::format(
                    F,
                    format!("negate must be 0 or 1, got {other:?}"),
                ));
            }
        };
        let mode = match fields.get("mode") {
            None => MapMode::Trinary,
            Some(m) => MapMode::parse(m).map_err(|e| GridError::format(F, e.to_string()))?,
        };
        let yaml = Self {
            image: get("image")?.to_string(),
            resolution: number("resolution")?,
            origin: [origin[0], origin[1], origin[2]],
            negate,
            occupied_thresh: number("occupied_thresh")?,
            free_thresh: number("free_thresh")?,
            mode,
        };
        if yaml.image.is_empty() {
            return Err(GridError::format(F, "image is empty"));
        }
        if yaml.resolution <= 0.0 {
            return Err(GridError::format(
                F,
                format!("resolution must be > 0, got {}", yaml.resolution),
            ));
        }
        check_thresholds(yaml.occupied_thresh, yaml.free_thresh)
            .map_err(|e| GridError::format(F, e.to_string()))?;
        Ok(yaml)
    }
}

fn check_thresholds(occupied: f64, free: f64) -> Result<(), GridError> {
    if !(0.0 <= free && free < occupied && occupied <= 1.0) {
        return Err(GridError::InvalidArgument {
            argument: "occupied_thresh/free_thresh",
            expected: "0 <= free_thresh < occupied_thresh <= 1".into(),
            got: format!("occupied_thresh={occupied}, free_thresh={free}"),
        });
    }
    Ok(())
}

fn strip_comment(line: &str) -> &str {
    let mut quote = None;
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '\'' | '"') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            (None, '#') => return &line[..i],
            _ => {}
        }
    }
    line
}

fn unquote(v: &str) -> &str {
    for q in ['"', '\''] {
        if let Some(inner) = v.strip_prefix(q).and_then(|s| s.strip_suffix(q)) {
            return inner;
        }
    }
    v
}

/// Encodes an 8-bit binary PGM (`P5`, maxval 255).
///
/// # Example
/// ```
/// use sogm_core::grid::ros::{decode_pgm, encode_pgm};
/// let pgm = encode_pgm(3, 1, &[0, 205, 254]);
/// assert!(pgm.starts_with(b"P5\n# written by sogm\n3 1\n255\n"));
/// assert_eq!(decode_pgm(&pgm)?, (3, 1, vec![0, 205, 254]));
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
pub fn encode_pgm(width: usize, height: usize, pixels: &[u8]) -> Vec<u8> {
    let mut out = format!("P5\n# written by sogm\n{width} {height}\n255\n").into_bytes();
    out.extend_from_slice(pixels);
    out
}

/// Decodes a binary (`P5`) or ASCII (`P2`) greyscale PGM into `(width, height, pixels)`,
/// rows as stored (top row first). Maxvals other than 255 are rescaled to 0..=255.
///
/// # Errors
/// [`GridError::Format`] for anything that is not a complete PGM; [`GridError::TooLarge`]
/// for a header asking for more than [`MAX_VALUES`](super::MAX_VALUES) pixels.
///
/// # Example
/// ```
/// use sogm_core::grid::ros::decode_pgm;
/// // an ASCII PGM with maxval 15, a comment, two rows
/// let (w, h, pixels) = decode_pgm(b"P2\n# made by hand\n2 2\n15\n0 15\n15 0\n")?;
/// assert_eq!((w, h, pixels), (2, 2, vec![0, 255, 255, 0])); // rescaled to 0..=255
/// assert!(decode_pgm(b"P5\n2 2\n255\n\x00").is_err()); // truncated
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
pub fn decode_pgm(bytes: &[u8]) -> Result<(usize, usize, Vec<u8>), GridError> {
    const F: &str = "PGM";
    let mut pos = 0usize;
    let mut token = || -> Result<String, GridError> {
        loop {
            while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
                pos += 1;
            }
            if pos < bytes.len() && bytes[pos] == b'#' {
                while pos < bytes.len() && bytes[pos] != b'\n' {
                    pos += 1;
                }
                continue;
            }
            break;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if start == pos {
            return Err(GridError::format(F, "truncated header"));
        }
        Ok(String::from_utf8_lossy(&bytes[start..pos]).into_owned())
    };
    let magic = token()?;
    let num = |t: String, what: &str| {
        t.parse::<u64>()
            .map_err(|_| GridError::format(F, format!("{what} is not a number: {t:?}")))
    };
    let width = num(token()?, "width")?;
    let height = num(token()?, "height")?;
    let maxval = num(token()?, "maxval")?;
    if width == 0 || height == 0 || maxval == 0 || maxval > 65535 {
        return Err(GridError::format(
            F,
            format!("bad header: width {width}, height {height}, maxval {maxval}"),
        ));
    }
    check_size(width, height, 1)?;
    let n = (width * height) as usize;
    let scale = |v: u64| -> u8 {
        if maxval == 255 {
            v.min(255) as u8
        } else {
            ((v.min(maxval) * 255 + maxval / 2) / maxval) as u8
        }
    };
    let pixels = match magic.as_str() {
        "P5" => {
            let data_start = pos + 1; // exactly one whitespace after maxval
            let bpp = if maxval < 256 { 1 } else { 2 };
            let data = bytes.get(data_start..data_start + n * bpp).ok_or_else(|| {
                GridError::format(
                    F,
                    format!(
                        "truncated: {width} x {height} pixels need {} bytes, found {}",
                        n * bpp,
                        bytes.len().saturating_sub(data_start)
                    ),
                )
            })?;
            if bpp == 1 {
                data.iter().map(|&v| scale(v as u64)).collect()
            } else {
                data.chunks_exact(2)
                    .map(|c| scale(u16::from_be_bytes([c[0], c[1]]) as u64))
                    .collect()
            }
        }
        "P2" => {
            // Every pixel is at least one digit after one whitespace: refuse a header that
            // asks for more pixels than the file could hold before allocating them.
            if bytes.len() < 2 * n {
                return Err(GridError::format(
                    F,
                    format!(
                        "truncated: {width} x {height} ASCII pixels need at least {} bytes, \
                         the file has {}",
                        2 * n,
                        bytes.len()
                    ),
                ));
            }
            let mut px = Vec::with_capacity(n);
            for _ in 0..n {
                px.push(scale(num(token()?, "pixel")?));
            }
            px
        }
        other => {
            return Err(GridError::format(
                F,
                format!("not a greyscale PGM (magic {other:?}, expected P5 or P2)"),
            ));
        }
    };
    Ok((width as usize, height as usize, pixels))
}

/// A map read from a `map_server` pair: its geometry, the occupancy values in
/// `nav_msgs/OccupancyGrid` order (row-major from the origin cell, `-1` unknown), and the
/// YAML fields.
///
/// # Example
/// ```
/// use sogm_core::grid::ros::{load_map_server, MapMode};
/// use sogm_core::grid::{GridGeometry, SemanticGrid};
/// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(2, 2, 0.05, [0.0, 0.0])?, &["obstacle"])?;
/// g.add_log_odds(1, 0, 0, -2.0)?; // free
/// let yaml = std::env::temp_dir().join(format!("sogm-doc-map-{}.yaml", std::process::id()));
/// g.save_map_server(0, &yaml, MapMode::Trinary, 0.65, 0.196)?;
/// let map = load_map_server(&yaml)?;
/// assert_eq!((map.occupancy[1], map.yaml.mode, map.geometry.width), (0, MapMode::Trinary, 2));
/// # std::fs::remove_file(&yaml).ok();
/// # std::fs::remove_file(yaml.with_extension("pgm")).ok();
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MapServerMap {
    /// Geometry from the image size, resolution and origin.
    pub geometry: GridGeometry,
    /// Occupancy `-1` or `0..=100` per cell.
    pub occupancy: Vec<i8>,
    /// The YAML fields.
    pub yaml: MapServerYaml,
}

/// Occupancy (`nav_msgs/OccupancyGrid` convention) of `pixels` (top row first, as in
/// the image) under `map_server`'s rule for `yaml` (see the [module docs](self)).
///
/// # Errors
/// [`GridError::LengthMismatch`] unless `pixels` holds `width * height` values.
///
/// # Example
/// ```
/// use sogm_core::grid::ros::{occupancy_from_pixels, MapMode, MapServerYaml};
/// let yaml = MapServerYaml::parse("image: m.pgm\nresolution: 1\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")?;
/// // the image's top row is the map's last row: black (occupied), grey (unknown) above white (free)
/// let occupancy = occupancy_from_pixels(2, 2, &[0, 205, 254, 254], &yaml)?;
/// assert_eq!(occupancy, vec![0, 0, 100, -1]);
/// let scale = MapServerYaml { mode: MapMode::Scale, ..yaml };
/// assert!((1..=99).contains(&occupancy_from_pixels(1, 1, &[128], &scale)?[0]));
/// assert!(occupancy_from_pixels(2, 2, &[0, 205, 254], &scale).is_err()); // a pixel short
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
pub fn occupancy_from_pixels(
    width: usize,
    height: usize,
    pixels: &[u8],
    yaml: &MapServerYaml,
) -> Result<Vec<i8>, GridError> {
    let n = width.saturating_mul(height);
    if pixels.len() != n {
        return Err(GridError::LengthMismatch {
            argument: "pixels",
            expected: n,
            got: pixels.len(),
        });
    }
    let mut out = vec![-1i8; n];
    for iy in 0..height {
        let row = height - 1 - iy;
        for ix in 0..width {
            let mut c = pixels[row * width + ix] as f64;
            if yaml.negate {
                c = 255.0 - c;
            }
            let value = match yaml.mode {
                MapMode::Raw => {
                    if c <= 100.0 {
                        c as i8
                    } else {
                        -1
                    }
                }
                _ => {
                    let p = (255.0 - c) / 255.0;
                    if p > yaml.occupied_thresh {
                        100
                    } else if p < yaml.free_thresh {
                        0
                    } else if yaml.mode == MapMode::Trinary {
                        -1
                    } else {
                        let ratio =
                            (p - yaml.free_thresh) / (yaml.occupied_thresh - yaml.free_thresh);
                        (1.0 + 98.0 * ratio) as i8
                    }
                }
            };
            out[iy * width + ix] = value;
        }
    }
    Ok(out)
}

/// Reads a `map_server` YAML file and its image.
///
/// # Errors
/// I/O errors naming the file, malformed YAML or PGM, a rotated map (yaw ≠ 0).
///
/// # Example
/// ```
/// use sogm_core::grid::ros::{load_map_server, MapMode};
/// use sogm_core::grid::{GridGeometry, SemanticGrid};
/// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(3, 2, 0.05, [-1.0, 0.5])?, &["obstacle"])?;
/// g.add_log_odds(0, 0, 0, 3.5)?; // occupied
/// g.add_log_odds(2, 1, 0, -2.0)?; // free
/// let yaml = std::env::temp_dir().join(format!("sogm-doc-load-{}.yaml", std::process::id()));
/// g.save_map_server(0, &yaml, MapMode::Trinary, 0.65, 0.196)?;
/// let map = load_map_server(&yaml)?;
/// assert_eq!(map.geometry, *g.geometry());
/// assert_eq!(map.occupancy, vec![100, -1, -1, -1, -1, 0]); // row 0 (the bottom) first
/// # std::fs::remove_file(&yaml).ok();
/// # std::fs::remove_file(yaml.with_extension("pgm")).ok();
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
pub fn load_map_server(yaml_path: impl AsRef<Path>) -> Result<MapServerMap, GridError> {
    let yaml_path = yaml_path.as_ref();
    let text = std::fs::read_to_string(yaml_path).map_err(|e| GridError::io(yaml_path, e))?;
    let yaml = MapServerYaml::parse(&text)?;
    if yaml.origin[2] != 0.0 {
        return Err(GridError::format(
            "map_server YAML",
            format!(
                "origin yaw {} is not supported: sogm grids are axis-aligned (yaw 0)",
                yaml.origin[2]
            ),
        ));
    }
    let image_path: PathBuf = {
        let p = Path::new(&yaml.image);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            yaml_path.parent().unwrap_or(Path::new(".")).join(p)
        }
    };
    let bytes = std::fs::read(&image_path).map_err(|e| GridError::io(&image_path, e))?;
    let (width, height, pixels) = decode_pgm(&bytes)?;
    let geometry = GridGeometry::new(
        width,
        height,
        yaml.resolution,
        [yaml.origin[0], yaml.origin[1]],
    )?;
    let occupancy = occupancy_from_pixels(width, height, &pixels, &yaml)?;
    Ok(MapServerMap {
        geometry,
        occupancy,
        yaml,
    })
}

impl SemanticGrid {
    /// One layer as `nav_msgs/OccupancyGrid` data (see the [module docs](self)).
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(2, 1, 1.0, [0.0, 0.0])?, &["obstacle"])?;
    /// g.add_log_odds(1, 0, 0, 3.5)?;
    /// assert_eq!(g.occupancy_grid_data(0)?, vec![-1, 97]);
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn occupancy_grid_data(&self, layer: usize) -> Result<Vec<i8>, GridError> {
        self.check_layer(layer)?;
        let n = self.n_layers();
        Ok((0..self.geometry.n_cells())
            .map(|c| {
                let i = c * n + layer;
                if self.counts[i] == 0 {
                    -1
                } else {
                    (100.0 * logodds::probability(self.log_odds[i] as f64)).round() as i8
                }
            })
            .collect())
    }

    /// The PGM pixels (top row first) `map_saver` would write for one layer.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::ros::MapMode;
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(2, 2, 1.0, [0.0, 0.0])?, &["obstacle"])?;
    /// g.add_log_odds(0, 0, 0, 3.5)?; // occupied, bottom left
    /// g.add_log_odds(1, 1, 0, -2.0)?; // free, top right
    /// let pixels = g.map_server_pixels(0, MapMode::Trinary, 0.65, 0.196)?;
    /// assert_eq!(pixels, vec![205, 254, 0, 205]); // top row first, 205 unknown
    /// assert!(g.map_server_pixels(0, MapMode::Raw, 0.65, 0.196).is_err());
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn map_server_pixels(
        &self,
        layer: usize,
        mode: MapMode,
        occupied_thresh: f64,
        free_thresh: f64,
    ) -> Result<Vec<u8>, GridError> {
        check_thresholds(occupied_thresh, free_thresh)?;
        if mode == MapMode::Raw {
            return Err(GridError::InvalidArgument {
                argument: "mode",
                expected: "trinary or scale for export".into(),
                got: "raw".into(),
            });
        }
        let data = self.occupancy_grid_data(layer)?;
        let (w, h) = (self.geometry.width, self.geometry.height);
        let n = self.n_layers();
        let mut pixels = vec![205u8; w * h];
        for iy in 0..h {
            let row = h - 1 - iy;
            for ix in 0..w {
                let c = iy * w + ix;
                let v = data[c];
                if v < 0 {
                    continue;
                }
                pixels[row * w + ix] = match mode {
                    MapMode::Trinary => {
                        let v = v as f64;
                        if v <= 100.0 * free_thresh {
                            254
                        } else if v >= 100.0 * occupied_thresh {
                            0
                        } else {
                            205
                        }
                    }
                    _ => {
                        let p = logodds::probability(self.log_odds[c * n + layer] as f64);
                        (255.0 * (1.0 - p)).round() as u8
                    }
                };
            }
        }
        Ok(pixels)
    }

    /// Writes one layer as a `map_server` pair: the YAML at `yaml_path` and the PGM beside
    /// it (same stem, `.pgm`), with `map_saver`'s thresholds `occupied_thresh` and
    /// `free_thresh` (the usual 0.65 and 0.196).
    ///
    /// # Errors
    /// A layer outside the grid, thresholds outside `0 <= free < occupied <= 1`, I/O
    /// errors naming the file.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::ros::MapMode;
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(4, 4, 0.05, [0.0, 0.0])?, &["obstacle"])?;
    /// g.add_log_odds(1, 1, 0, 3.5)?;
    /// let yaml = std::env::temp_dir().join(format!("sogm-doc-save-{}.yaml", std::process::id()));
    /// g.save_map_server(0, &yaml, MapMode::Trinary, 0.65, 0.196)?;
    /// let text = std::fs::read_to_string(&yaml).unwrap();
    /// assert!(text.contains("resolution: 0.05") && yaml.with_extension("pgm").exists());
    /// # std::fs::remove_file(&yaml).ok();
    /// # std::fs::remove_file(yaml.with_extension("pgm")).ok();
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn save_map_server(
        &self,
        layer: usize,
        yaml_path: impl AsRef<Path>,
        mode: MapMode,
        occupied_thresh: f64,
        free_thresh: f64,
    ) -> Result<(), GridError> {
        let yaml_path = yaml_path.as_ref();
        let pixels = self.map_server_pixels(layer, mode, occupied_thresh, free_thresh)?;
        let image_path = yaml_path.with_extension("pgm");
        let image_name = image_path
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .ok_or_else(|| GridError::InvalidArgument {
                argument: "yaml_path",
                expected: "a file path".into(),
                got: yaml_path.display().to_string(),
            })?;
        let yaml = MapServerYaml {
            image: image_name,
            resolution: self.geometry.resolution,
            origin: [self.geometry.origin[0], self.geometry.origin[1], 0.0],
            negate: false,
            occupied_thresh,
            free_thresh,
            mode,
        };
        let pgm = encode_pgm(self.geometry.width, self.geometry.height, &pixels);
        std::fs::write(&image_path, pgm).map_err(|e| GridError::io(&image_path, e))?;
        std::fs::write(yaml_path, yaml.to_yaml()).map_err(|e| GridError::io(yaml_path, e))?;
        Ok(())
    }

    /// Makes occupancy values (`nav_msgs/OccupancyGrid` order, `-1` unknown, `0..=100`)
    /// the prior of one layer: known cells get `logit(v / 100)` clipped to `[eps, 1 - eps]`
    /// and then to the layer's bounds, and count as observed once; unknown cells are reset.
    ///
    /// # Errors
    /// A wrong length or a value outside `-1..=100`; the grid is unchanged.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(3, 1, 1.0, [0.0, 0.0])?, &["obstacle"])?;
    /// g.set_occupancy_prior(0, &[-1, 0, 100], 0.01)?;
    /// assert_eq!((g.count_at(0, 0, 0)?, g.count_at(1, 0, 0)?), (0, 1)); // unknown stays unobserved
    /// assert_eq!(g.log_odds_at(1, 0, 0)?, -2.0); // logit(0.01) clamped to the layer's bound
    /// assert!(g.set_occupancy_prior(0, &[-1, 0, 101], 0.01).is_err());
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn set_occupancy_prior(
        &mut self,
        layer: usize,
        occupancy: &[i8],
        eps: f64,
    ) -> Result<(), GridError> {
        self.check_layer(layer)?;
        if occupancy.len() != self.geometry.n_cells() {
            return Err(GridError::LengthMismatch {
                argument: "occupancy",
                expected: self.geometry.n_cells(),
                got: occupancy.len(),
            });
        }
        if let Some(i) = occupancy.iter().position(|&v| !(-1..=100).contains(&v)) {
            return Err(GridError::InvalidArgument {
                argument: "occupancy",
                expected: "values -1 (unknown) or 0..=100".into(),
                got: format!("{} at index {i}", occupancy[i]),
            });
        }
        if !(eps > 0.0 && eps < 0.5) {
            return Err(GridError::InvalidArgument {
                argument: "eps",
                expected: "0 < eps < 0.5".into(),
                got: format!("{eps}"),
            });
        }
        let log_odds: Vec<f32> = occupancy
            .iter()
            .map(|&v| logodds::logit_clipped(v.max(0) as f64 / 100.0, eps) as f32)
            .collect();
        let known: Vec<bool> = occupancy.iter().map(|&v| v >= 0).collect();
        self.set_layer_prior(layer, &log_odds, &known)
    }
}

impl SemanticGrid {
    /// Makes a map read with [`load_map_server`] the prior of one layer (see
    /// [`set_occupancy_prior`](Self::set_occupancy_prior)).
    ///
    /// # Errors
    /// [`GridError::GeometryMismatch`] unless the map has this grid's geometry.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::ros::{load_map_server, MapMode};
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let geometry = GridGeometry::new(3, 2, 0.05, [0.0, 0.0])?;
    /// let mut map = SemanticGrid::with_layer_names(geometry, &["obstacle"])?;
    /// map.add_log_odds(2, 1, 0, 3.5)?;
    /// let yaml = std::env::temp_dir().join(format!("sogm-doc-prior-{}.yaml", std::process::id()));
    /// map.save_map_server(0, &yaml, MapMode::Trinary, 0.65, 0.196)?;
    /// // a new semantic grid starts from the saved occupancy map in its obstacle layer
    /// let mut g = SemanticGrid::with_layer_names(geometry, &["anomaly", "obstacle"])?;
    /// g.set_map_server_prior(1, &load_map_server(&yaml)?, 0.03)?;
    /// assert!(g.probability(2, 1, 1)? > 0.9 && !g.is_observed(0, 0));
    /// # std::fs::remove_file(&yaml).ok();
    /// # std::fs::remove_file(yaml.with_extension("pgm")).ok();
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn set_map_server_prior(
        &mut self,
        layer: usize,
        map: &MapServerMap,
        eps: f64,
    ) -> Result<(), GridError> {
        if map.geometry != self.geometry {
            return Err(GridError::GeometryMismatch {
                expected: self.geometry.to_string(),
                got: map.geometry.to_string(),
            });
        }
        self.set_occupancy_prior(layer, &map.occupancy, eps)
    }
}

//! nav2 `map_server` map files: a YAML file of seven keys and the PGM (P5 or P2) or PNG image
//! it names, into an [`OccupancyGrid`].
//!
//! The YAML is read by a small strict parser of the flat format nav2 writes (`key: value` lines,
//! `#` comments, `origin` as a flow list `[x, y, yaw]`): unknown, repeated or missing keys are
//! errors with their line. Keys, as nav2 defines them:
//!
//! | key | meaning |
//! |---|---|
//! | `image` | the image file, relative to the YAML file's folder |
//! | `resolution` | metres per cell (positive) |
//! | `origin` | `[x, y, yaw]`: pose of the lower-left pixel's lower-left corner in the map frame |
//! | `negate` | `0` (white is free) or `1` (black is free) |
//! | `occupied_thresh`, `free_thresh` | occupancy probability above which a pixel is occupied, below which it is free; `0 ≤ free < occupied ≤ 1` |
//! | `mode` | `trinary` (default: 100 / 0 / −1), `scale` (between the thresholds 1–99; transparent pixels unknown) or `raw` (the grey value is the cell value; above 100 unknown) |
//!
//! A pixel's occupancy is `p = (255 − v) / 255` for grey value `v` (`v / 255` when negated),
//! colour pixels averaged over their channels, 16-bit images scaled to 8 bits: the image's top row
//! is the grid's top row. Both files are read by [`read_limited`] under
//! [`MAX_MAP_YAML_BYTES`] and [`MAX_MAP_IMAGE_BYTES`], and the image's size is checked against
//! [`MAX_GRID_SIDE`] and [`MAX_GRID_CELLS`] from its header, before any pixel is decoded.

use std::fmt;
use std::path::{Path, PathBuf};

use super::{GridError, OccupancyGrid, UNKNOWN};
use crate::input_file::{read_limited, InputFileError};
use crate::limits::{MAX_GRID_CELLS, MAX_GRID_SIDE, MAX_MAP_IMAGE_BYTES, MAX_MAP_YAML_BYTES};

/// An error of [`load_map`]: the file it is in (the YAML or the image), the 1-based line where
/// one applies (0 otherwise), and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct MapError {
    /// The file with the problem.
    pub file: PathBuf,
    /// 1-based line in the YAML file; 0 when the error has no line.
    pub line: usize,
    /// What is wrong.
    pub kind: MapErrorKind,
}

impl fmt::Display for MapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(f, "{}:{}: {}", self.file.display(), self.line, self.kind)
        } else {
            write!(f, "{}: {}", self.file.display(), self.kind)
        }
    }
}

impl std::error::Error for MapError {}

/// What is wrong with a map file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MapErrorKind {
    /// The file could not be read (missing, not a regular file, over its size limit).
    #[error("{0}")]
    File(InputFileError),
    /// A YAML line is not `key: value`.
    #[error("expected `key: value`, found {0:?}")]
    Syntax(String),
    /// A key the format does not have.
    #[error(
        "unknown key `{0}` (expected image, resolution, origin, negate, occupied_thresh, free_thresh, mode)"
    )]
    UnknownKey(String),
    /// A key given twice.
    #[error("`{0}` is given twice")]
    DuplicateKey(&'static str),
    /// A required key is missing.
    #[error("`{0}` is missing")]
    MissingKey(&'static str),
    /// A value that does not parse or is out of range.
    #[error("`{key}`: {message}")]
    Value {
        /// The key.
        key: &'static str,
        /// Why the value is refused.
        message: String,
    },
    /// The thresholds are not `0 ≤ free_thresh < occupied_thresh ≤ 1`.
    #[error("thresholds must satisfy 0 ≤ free_thresh < occupied_thresh ≤ 1, found free_thresh {free} and occupied_thresh {occupied}")]
    Thresholds {
        /// `free_thresh`.
        free: f64,
        /// `occupied_thresh`.
        occupied: f64,
    },
    /// The image is not a PGM or PNG this reader understands, or is damaged.
    #[error("not a readable image: {0}")]
    Image(String),
    /// The image ends before its pixels do.
    #[error("truncated image: {expected} pixel bytes expected, {found} found")]
    Truncated {
        /// Bytes the header promises.
        expected: usize,
        /// Bytes present.
        found: usize,
    },
    /// The image header gives more pixels than the limits.
    #[error("image of {width} × {height} pixels is larger than the limit of {max_side} a side and {max_cells} pixels")]
    ImageTooLarge {
        /// Columns.
        width: u64,
        /// Rows.
        height: u64,
        /// [`MAX_GRID_SIDE`].
        max_side: usize,
        /// [`MAX_GRID_CELLS`].
        max_cells: usize,
    },
    /// The cells do not make a grid (resolution, origin or extent out of the limits).
    #[error("{0}")]
    Grid(GridError),
}

/// How grey values become cell values (nav2's `mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapMode {
    /// 100 above `occupied_thresh`, 0 below `free_thresh`, −1 between.
    Trinary,
    /// As trinary, but between the thresholds 1–99 in proportion; transparent pixels −1.
    Scale,
    /// The grey value is the cell value; values above 100 are unknown.
    Raw,
}

/// The map YAML's values.
#[derive(Debug, Clone, PartialEq)]
struct MapYaml {
    image: String,
    resolution: f64,
    origin: [f64; 3],
    negate: bool,
    occupied_thresh: f64,
    free_thresh: f64,
    mode: MapMode,
}

/// Reads a nav2 map YAML file and its image into an occupancy grid.
///
/// ```no_run
/// let grid = planner::occupancy::load_map("fixtures/maps/depot.yaml".as_ref()).unwrap();
/// assert_eq!((grid.width(), grid.height()), (604, 307));
/// ```
pub fn load_map(path: &Path) -> Result<OccupancyGrid, MapError> {
    let at = |line: usize, kind: MapErrorKind| MapError {
        file: path.to_path_buf(),
        line,
        kind,
    };
    let bytes = read_limited(path, MAX_MAP_YAML_BYTES).map_err(|e| at(0, MapErrorKind::File(e)))?;
    let text =
        String::from_utf8(bytes).map_err(|_| at(0, MapErrorKind::Syntax("the file is not UTF-8".into())))?;
    let yaml = parse_yaml(&text).map_err(|(line, kind)| at(line, kind))?;
    let image_path = path.parent().unwrap_or(Path::new("")).join(&yaml.image);
    let image_error = |kind: MapErrorKind| MapError {
        file: image_path.clone(),
        line: 0,
        kind,
    };
    let image =
        read_limited(&image_path, MAX_MAP_IMAGE_BYTES).map_err(|e| image_error(MapErrorKind::File(e)))?;
    let pixels = decode_image(&image).map_err(image_error)?;
    let cells = to_cells(&pixels, &yaml);
    OccupancyGrid::from_cells(pixels.width, pixels.height, yaml.resolution, yaml.origin, cells)
        .map_err(|e| at(0, MapErrorKind::Grid(e)))
}

fn parse_yaml(text: &str) -> Result<MapYaml, (usize, MapErrorKind)> {
    const KEYS: [&str; 7] = [
        "image",
        "resolution",
        "origin",
        "negate",
        "occupied_thresh",
        "free_thresh",
        "mode",
    ];
    let mut values: [Option<(usize, String)>; 7] = Default::default();
    for (number, raw) in text.lines().enumerate() {
        let line = number + 1;
        let content = strip_comment(raw).trim();
        if content.is_empty() || (line == 1 && content == "---") {
            continue;
        }
        let Some((key, value)) = content.split_once(':') else {
            return Err((line, MapErrorKind::Syntax(content.to_owned())));
        };
        let (key, value) = (key.trim(), value.trim());
        if raw.starts_with(char::is_whitespace) || value.is_empty() {
            return Err((line, MapErrorKind::Syntax(content.to_owned())));
        }
        let Some(slot) = KEYS.iter().position(|k| *k == key) else {
            return Err((line, MapErrorKind::UnknownKey(key.to_owned())));
        };
        if values[slot].is_some() {
            return Err((line, MapErrorKind::DuplicateKey(KEYS[slot])));
        }
        values[slot] = Some((line, unquote(value).to_owned()));
    }
    let last_line = text.lines().count().max(1);
    let get = |slot: usize| {
        values[slot]
            .clone()
            .ok_or((last_line, MapErrorKind::MissingKey(KEYS[slot])))
    };
    let bad = |line: usize, key: &'static str, message: String| (line, MapErrorKind::Value { key, message });
    let number = |slot: usize| -> Result<(usize, f64), (usize, MapErrorKind)> {
        let (line, value) = get(slot)?;
        match value.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok((line, v)),
            _ => Err(bad(line, KEYS[slot], format!("{value:?} is not a finite number"))),
        }
    };
    let (_, image) = get(0)?;
    let (resolution_line, resolution) = number(1)?;
    if resolution <= 0.0 {
        return Err(bad(
            resolution_line,
            "resolution",
            format!("{resolution} must be positive"),
        ));
    }
    let (origin_line, origin_text) = get(2)?;
    let origin = parse_origin(&origin_text).ok_or_else(|| {
        bad(
            origin_line,
            "origin",
            format!("{origin_text:?} is not a list of three finite numbers [x, y, yaw]"),
        )
    })?;
    let (negate_line, negate_text) = get(3)?;
    let negate = match negate_text.as_str() {
        "0" | "false" => false,
        "1" | "true" => true,
        other => return Err(bad(negate_line, "negate", format!("{other:?} is not 0 or 1"))),
    };
    let (occupied_line, occupied_thresh) = number(4)?;
    let (_, free_thresh) = number(5)?;
    if !(0.0 <= free_thresh && free_thresh < occupied_thresh && occupied_thresh <= 1.0) {
        return Err((
            occupied_line,
            MapErrorKind::Thresholds {
                free: free_thresh,
                occupied: occupied_thresh,
            },
        ));
    }
    let mode = match &values[6] {
        None => MapMode::Trinary,
        Some((line, mode)) => match mode.as_str() {
            "trinary" => MapMode::Trinary,
            "scale" => MapMode::Scale,
            "raw" => MapMode::Raw,
            other => {
                return Err(bad(
                    *line,
                    "mode",
                    format!("{other:?} is not trinary, scale or raw"),
                ))
            }
        },
    };
    Ok(MapYaml {
        image,
        resolution,
        origin,
        negate,
        occupied_thresh,
        free_thresh,
        mode,
    })
}

/// The line without a `#` comment (a `#` at the start or after white space, outside quotes).
fn strip_comment(line: &str) -> &str {
    let mut quote = None;
    let mut previous_space = true;
    for (index, c) in line.char_indices() {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if c == '"' || c == '\'' => quote = Some(c),
            None if c == '#' && previous_space => return &line[..index],
            None => {}
        }
        previous_space = c.is_whitespace();
    }
    line
}

fn unquote(value: &str) -> &str {
    for q in ['"', '\''] {
        if let Some(inner) = value.strip_prefix(q).and_then(|v| v.strip_suffix(q)) {
            return inner;
        }
    }
    value
}

fn parse_origin(text: &str) -> Option<[f64; 3]> {
    let inner = text.strip_prefix('[')?.strip_suffix(']')?;
    let parts: Vec<f64> = inner
        .split(',')
        .map(|p| p.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect::<Option<_>>()?;
    parts.try_into().ok()
}

/// A decoded image: grey value 0–255 per pixel (colour averaged) and alpha, top row first.
struct Pixels {
    width: usize,
    height: usize,
    grey: Vec<u8>,
    alpha: Option<Vec<u8>>,
}

fn check_size(width: u64, height: u64) -> Result<(), MapErrorKind> {
    if width > MAX_GRID_SIDE as u64 || height > MAX_GRID_SIDE as u64 || width * height > MAX_GRID_CELLS as u64
    {
        return Err(MapErrorKind::ImageTooLarge {
            width,
            height,
            max_side: MAX_GRID_SIDE,
            max_cells: MAX_GRID_CELLS,
        });
    }
    if width == 0 || height == 0 {
        return Err(MapErrorKind::Image(format!(
            "the image has {width} × {height} pixels"
        )));
    }
    Ok(())
}

fn decode_image(bytes: &[u8]) -> Result<Pixels, MapErrorKind> {
    match bytes {
        [b'P', b'5' | b'2', ..] => decode_pgm(bytes),
        [0x89, b'P', b'N', b'G', ..] => decode_png(bytes),
        _ => Err(MapErrorKind::Image(
            "neither a PGM (P5, P2) nor a PNG file".to_owned(),
        )),
    }
}

/// Netpbm grey maps: binary P5 (1 or 2 bytes a pixel, big-endian) and plain P2.
fn decode_pgm(bytes: &[u8]) -> Result<Pixels, MapErrorKind> {
    let plain = bytes[1] == b'2';
    let mut position = 2;
    let mut header = [0u64; 3];
    for (index, value) in header.iter_mut().enumerate() {
        *value = pgm_number(bytes, &mut position).ok_or_else(|| {
            MapErrorKind::Image(format!(
                "the PGM header's {} is missing or not a number",
                ["width", "height", "maximum grey value"][index]
            ))
        })?;
    }
    let [width, height, max_value] = header;
    check_size(width, height)?;
    if !(1..=65535).contains(&max_value) {
        return Err(MapErrorKind::Image(format!(
            "the PGM's maximum grey value {max_value} is not within 1–65535"
        )));
    }
    let count = (width * height) as usize;
    let scale = |v: u64| ((v.min(max_value) * 255 + max_value / 2) / max_value) as u8;
    let mut grey = Vec::with_capacity(count);
    if plain {
        for found in 0..count {
            let value = pgm_number(bytes, &mut position).ok_or(MapErrorKind::Truncated {
                expected: count,
                found,
            })?;
            grey.push(scale(value));
        }
    } else {
        // One white-space byte ends the header.
        position += 1;
        let width_bytes = if max_value < 256 { 1 } else { 2 };
        let data = bytes.get(position..).unwrap_or_default();
        if data.len() < count * width_bytes {
            return Err(MapErrorKind::Truncated {
                expected: count * width_bytes,
                found: data.len(),
            });
        }
        if width_bytes == 1 {
            grey.extend(data[..count].iter().map(|&v| scale(u64::from(v))));
        } else {
            grey.extend(
                data[..2 * count]
                    .chunks_exact(2)
                    .map(|pair| scale(u64::from(u16::from_be_bytes([pair[0], pair[1]])))),
            );
        }
    }
    Ok(Pixels {
        width: width as usize,
        height: height as usize,
        grey,
        alpha: None,
    })
}

/// The next decimal number of a PGM header or plain body, skipping white space and comments.
fn pgm_number(bytes: &[u8], position: &mut usize) -> Option<u64> {
    loop {
        match bytes.get(*position)? {
            b'#' => {
                while *bytes.get(*position)? != b'\n' {
                    *position += 1;
                }
            }
            c if c.is_ascii_whitespace() => *position += 1,
            _ => break,
        }
    }
    let start = *position;
    while bytes.get(*position).is_some_and(u8::is_ascii_digit) {
        *position += 1;
    }
    std::str::from_utf8(&bytes[start..*position]).ok()?.parse().ok()
}

fn decode_png(bytes: &[u8]) -> Result<Pixels, MapErrorKind> {
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    // Palettes and low bit depths to 8-bit samples, 16 bits to 8.
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let header = decoder
        .read_header_info()
        .map_err(|e| MapErrorKind::Image(format!("PNG: {e}")))?;
    check_size(u64::from(header.width), u64::from(header.height))?;
    let mut reader = decoder
        .read_info()
        .map_err(|e| MapErrorKind::Image(format!("PNG: {e}")))?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| MapErrorKind::Image("PNG: the image is too large".to_owned()))?;
    let mut buffer = vec![0u8; size];
    let frame = reader.next_frame(&mut buffer).map_err(|e| match e {
        png::DecodingError::IoError(_) => MapErrorKind::Truncated {
            expected: size,
            found: 0,
        },
        e => MapErrorKind::Image(format!("PNG: {e}")),
    })?;
    let (width, height) = (frame.width as usize, frame.height as usize);
    let channels = frame.color_type.samples();
    let data = &buffer[..frame.buffer_size()];
    let mut grey = Vec::with_capacity(width * height);
    let has_alpha = matches!(
        frame.color_type,
        png::ColorType::GrayscaleAlpha | png::ColorType::Rgba
    );
    let mut alpha = has_alpha.then(|| Vec::with_capacity(width * height));
    for row in data.chunks_exact(frame.line_size).take(height) {
        for pixel in row.chunks_exact(channels).take(width) {
            let colour = if has_alpha { &pixel[..channels - 1] } else { pixel };
            let sum: u32 = colour.iter().map(|&v| u32::from(v)).sum();
            grey.push(((sum + colour.len() as u32 / 2) / colour.len() as u32) as u8);
            if let Some(alpha) = alpha.as_mut() {
                alpha.push(pixel[channels - 1]);
            }
        }
    }
    Ok(Pixels {
        width,
        height,
        grey,
        alpha,
    })
}

/// Cell values per nav2's map_server (`map_io.cpp`), bottom row first.
fn to_cells(pixels: &Pixels, yaml: &MapYaml) -> Vec<i8> {
    let (width, height) = (pixels.width, pixels.height);
    let mut cells = vec![UNKNOWN; width * height];
    for image_row in 0..height {
        let row = height - 1 - image_row;
        for column in 0..width {
            let pixel = image_row * width + column;
            let grey = pixels.grey[pixel];
            let value = match yaml.mode {
                MapMode::Raw => {
                    if grey <= 100 {
                        grey as i8
                    } else {
                        UNKNOWN
                    }
                }
                MapMode::Trinary | MapMode::Scale => {
                    let shade = f64::from(grey) / 255.0;
                    let occupancy = if yaml.negate { shade } else { 1.0 - shade };
                    let transparent = pixels.alpha.as_ref().is_some_and(|a| a[pixel] < 255);
                    if yaml.mode == MapMode::Scale && transparent {
                        UNKNOWN
                    } else if occupancy > yaml.occupied_thresh {
                        100
                    } else if occupancy < yaml.free_thresh {
                        0
                    } else if yaml.mode == MapMode::Trinary {
                        UNKNOWN
                    } else {
                        let fraction =
                            (occupancy - yaml.free_thresh) / (yaml.occupied_thresh - yaml.free_thresh);
                        (1.0 + 98.0 * fraction).round().clamp(1.0, 99.0) as i8
                    }
                }
            };
            cells[row * width + column] = value;
        }
    }
    cells
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh folder under the system's temporary folder, removed on drop.
    struct Folder(PathBuf);

    impl Folder {
        fn new(name: &str) -> Self {
            let path = std::env::temp_dir().join(format!("planner-map-{name}-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&path);
            std::fs::create_dir_all(&path).unwrap();
            Self(path)
        }

        fn write(&self, name: &str, bytes: &[u8]) -> PathBuf {
            let path = self.0.join(name);
            std::fs::write(&path, bytes).unwrap();
            path
        }
    }

    impl Drop for Folder {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    const YAML: &str = "image: map.pgm\nresolution: 0.5\norigin: [1.0, 2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n";

    /// 3 × 2 pixels, top row: white, black, grey 150 (occupancy 0.41: unknown); bottom row: black, white, white.
    fn pgm_p5() -> Vec<u8> {
        let mut bytes = b"P5\n# a comment\n3 2\n255\n".to_vec();
        bytes.extend([254, 0, 150, 0, 255, 255]);
        bytes
    }

    fn error_of(folder: &Folder, yaml: &str, image: &[u8]) -> String {
        folder.write("map.pgm", image);
        let path = folder.write("map.yaml", yaml.as_bytes());
        load_map(&path).unwrap_err().to_string()
    }

    #[test]
    fn trinary_p5_and_p2_give_the_same_cells_bottom_row_first() {
        let folder = Folder::new("trinary");
        folder.write("map.pgm", &pgm_p5());
        let path = folder.write("map.yaml", YAML.as_bytes());
        let grid = load_map(&path).unwrap();
        assert_eq!(grid.cells(), &[100, 0, 0, 0, 100, -1]);
        assert_eq!(grid.origin(), [1.0, 2.0, 0.0]);
        folder.write("map.pgm", b"P2\n3 2\n255\n254 0 150\n0 255 255\n");
        assert_eq!(load_map(&path).unwrap().cells(), grid.cells());
        // 16-bit P5: the same picture.
        let mut wide = b"P5 3 2 65535\n".to_vec();
        for v in [65534u16, 0, 38550, 0, 65535, 65535] {
            wide.extend(v.to_be_bytes());
        }
        folder.write("map.pgm", &wide);
        assert_eq!(load_map(&path).unwrap().cells(), grid.cells());
    }

    #[test]
    fn negate_scale_and_raw_follow_map_server() {
        let folder = Folder::new("modes");
        folder.write("map.pgm", &pgm_p5());
        let negated = YAML.replace("negate: 0", "negate: 1");
        let path = folder.write("map.yaml", negated.as_bytes());
        assert_eq!(load_map(&path).unwrap().cells(), &[0, 100, 100, 100, 0, -1]);
        let scale = format!("{YAML}mode: scale\n");
        let path = folder.write("map.yaml", scale.as_bytes());
        // Grey 150: occupancy 0.412, 0.40 of the way from free to occupied: 1 + 98·0.40 rounded.
        assert_eq!(load_map(&path).unwrap().cells()[5], 41);
        // A mid grey 128 (0.498): 0.62 of the way.
        folder.write("map.pgm", b"P2 1 1 255 128");
        assert_eq!(load_map(&path).unwrap().cells(), &[62]);
        let raw = format!("{YAML}mode: raw\n");
        let path = folder.write("map.yaml", raw.as_bytes());
        folder.write("map.pgm", b"P2 2 1 255 100 101");
        assert_eq!(load_map(&path).unwrap().cells(), &[100, -1]);
    }

    #[test]
    fn png_grey_and_rgba_decode_like_pgm() {
        let folder = Folder::new("png");
        let mut encoded = Vec::new();
        {
            let mut encoder = png::Encoder::new(&mut encoded, 3, 2);
            encoder.set_color(png::ColorType::Rgba);
            let mut writer = encoder.write_header().unwrap();
            let mut data = Vec::new();
            for grey in [254u8, 0, 150, 0, 255, 255] {
                data.extend([grey, grey, grey, 255]);
            }
            writer.write_image_data(&data).unwrap();
        }
        folder.write("map.png", &encoded);
        let yaml = YAML.replace("map.pgm", "map.png");
        let path = folder.write("map.yaml", yaml.as_bytes());
        assert_eq!(load_map(&path).unwrap().cells(), &[100, 0, 0, 0, 100, -1]);
        // A truncated PNG is an error naming the image.
        folder.write("map.png", &encoded[..encoded.len() - 20]);
        let error = load_map(&path).unwrap_err();
        assert!(error.file.ends_with("map.png"), "{error}");
    }

    #[test]
    fn bad_files_name_the_file_line_and_problem() {
        let folder = Folder::new("errors");
        let cases: [(String, &[u8], &str); 9] = [
            (
                YAML.replace("0.5", "-0.5"),
                &pgm_p5(),
                "map.yaml:2: `resolution`: -0.5 must be positive",
            ),
            (
                YAML.replace("free_thresh: 0.25", "free_thresh: 0.7"),
                &pgm_p5(),
                "map.yaml:5: thresholds must satisfy",
            ),
            (
                YAML.replace("negate: 0\n", ""),
                &pgm_p5(),
                "map.yaml:5: `negate` is missing",
            ),
            (
                format!("{YAML}colour: 1\n"),
                &pgm_p5(),
                "map.yaml:7: unknown key `colour`",
            ),
            (
                YAML.replace("[1.0, 2.0, 0.0]", "[1.0, 2.0]"),
                &pgm_p5(),
                "map.yaml:3: `origin`",
            ),
            (
                YAML.to_owned(),
                &pgm_p5()[..25],
                "map.pgm: truncated image: 6 pixel bytes expected, 2 found",
            ),
            (
                YAML.to_owned(),
                b"P2 3 2 255 1 2 3",
                "map.pgm: truncated image: 6 pixel bytes expected, 3 found",
            ),
            (
                YAML.to_owned(),
                b"P5 9000 9000 255\n",
                "map.pgm: image of 9000 × 9000 pixels is larger than the limit",
            ),
            (YAML.to_owned(), b"GIF89a", "map.pgm: not a readable image"),
        ];
        for (yaml, image, expected) in cases {
            let message = error_of(&folder, &yaml, image);
            assert!(
                message.contains(expected),
                "{message:?} should contain {expected:?}"
            );
        }
        let path = folder.write("map.yaml", YAML.replace("map.pgm", "gone.pgm").as_bytes());
        let message = load_map(&path).unwrap_err().to_string();
        assert!(message.contains("gone.pgm: cannot read the file"), "{message}");
    }
}

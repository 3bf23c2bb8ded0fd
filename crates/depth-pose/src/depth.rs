//! Depth images (16-bit PNG, raw Z16) and the robust depth of a keypoint.

use std::fs::File;
use std::io::{BufRead, BufReader, Cursor, Seek};
use std::path::Path;

use nalgebra::Point2;

use crate::error::{DepthPoseError, check_setting};

/// The largest patch radius [`PatchDepthSettings::patch_radius_px`] allows (a 15 × 15 patch).
pub const MAX_PATCH_RADIUS_PX: u32 = 7;
const MAX_PATCH_PIXELS: usize =
    ((2 * MAX_PATCH_RADIUS_PX + 1) * (2 * MAX_PATCH_RADIUS_PX + 1)) as usize;

/// An owned depth image: raw 16-bit values, row-major, and the metres per unit.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    width: u32,
    height: u32,
    data: Vec<u16>,
    depth_scale_m: f64,
}

/// A borrowed depth image (for example a ROS `16UC1` buffer converted to `u16`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthView<'a> {
    width: u32,
    height: u32,
    data: &'a [u16],
    depth_scale_m: f64,
}

fn check_scale(depth_scale_m: f64) -> Result<(), DepthPoseError> {
    check_setting(
        "depth_scale_m",
        depth_scale_m,
        1e-6,
        1.0,
        "metres per depth unit in [1e-6, 1] (D400 default 0.001)",
    )?;
    Ok(())
}

impl<'a> DepthView<'a> {
    /// A view of `data` (`width * height` values, row-major); raw 0 means "no depth".
    ///
    /// # Errors
    /// [`DepthPoseError::Z16Length`] when the length does not match, [`DepthPoseError::InvalidSetting`]
    /// when the depth scale is not in `[1e-6, 1]` metres per unit.
    pub fn try_new(
        width: u32,
        height: u32,
        data: &'a [u16],
        depth_scale_m: f64,
    ) -> Result<Self, DepthPoseError> {
        check_scale(depth_scale_m)?;
        let expected = width as usize * height as usize;
        if data.len() != expected || expected == 0 {
            return Err(DepthPoseError::Z16Length {
                width,
                height,
                expected_bytes: 2 * expected,
                got_bytes: 2 * data.len(),
            });
        }
        Ok(Self {
            width,
            height,
            data,
            depth_scale_m,
        })
    }

    /// Width in pixels.
    #[must_use]
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    #[must_use]
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Metres per raw unit.
    #[must_use]
    pub fn depth_scale_m(&self) -> f64 {
        self.depth_scale_m
    }

    /// The raw value at a pixel (0 = no depth), `None` outside the image.
    #[must_use]
    pub fn raw(&self, x: u32, y: u32) -> Option<u16> {
        (x < self.width && y < self.height)
            .then(|| self.data[y as usize * self.width as usize + x as usize])
    }

    /// The raw values, row-major.
    #[must_use]
    pub fn data(&self) -> &'a [u16] {
        self.data
    }
}

impl DepthImage {
    /// An image from raw values (`width * height`, row-major).
    ///
    /// # Errors
    /// As [`DepthView::try_new`].
    pub fn try_new(
        width: u32,
        height: u32,
        data: Vec<u16>,
        depth_scale_m: f64,
    ) -> Result<Self, DepthPoseError> {
        DepthView::try_new(width, height, &data, depth_scale_m)?;
        Ok(Self {
            width,
            height,
            data,
            depth_scale_m,
        })
    }

    /// Decodes a raw Z16 buffer: little-endian `u16`, row-major, as librealsense and the
    /// RealSense Viewer's `.raw` export write it.
    ///
    /// # Errors
    /// [`DepthPoseError::Z16Length`] when `bytes.len() != 2 * width * height`.
    pub fn from_z16_bytes(
        width: u32,
        height: u32,
        bytes: &[u8],
        depth_scale_m: f64,
    ) -> Result<Self, DepthPoseError> {
        let expected = 2 * width as usize * height as usize;
        if bytes.len() != expected || expected == 0 {
            return Err(DepthPoseError::Z16Length {
                width,
                height,
                expected_bytes: expected,
                got_bytes: bytes.len(),
            });
        }
        let data = bytes
            .chunks_exact(2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]))
            .collect();
        Self::try_new(width, height, data, depth_scale_m)
    }

    /// Decodes a 16-bit single-channel (grayscale) PNG, as `cv2.imwrite` and the RealSense
    /// tools write depth, of any size up to [`MAX_PNG_PIXELS`]. Where the size is known (the
    /// intrinsics'), [`DepthImage::from_png_bytes_sized`] checks it instead.
    ///
    /// # Errors
    /// [`DepthPoseError::Png`] when the bytes are not a PNG or the PNG is not 16-bit grayscale;
    /// [`DepthPoseError::PngTooLarge`] when its header declares more than [`MAX_PNG_PIXELS`]
    /// (checked before any pixel is decoded).
    pub fn from_png_bytes(bytes: &[u8], depth_scale_m: f64) -> Result<Self, DepthPoseError> {
        decode_png(Cursor::new(bytes), None, depth_scale_m)
    }

    /// Decodes a 16-bit grayscale PNG that must be `width` × `height` pixels (the intrinsics'
    /// size). The size the PNG's header (IHDR) declares is checked before anything is decoded
    /// or allocated, so a small file declaring a huge image costs nothing.
    ///
    /// # Errors
    /// [`DepthPoseError::SizeMismatch`] when the header declares another size, otherwise as
    /// [`DepthImage::from_png_bytes`].
    pub fn from_png_bytes_sized(
        bytes: &[u8],
        width: u32,
        height: u32,
        depth_scale_m: f64,
    ) -> Result<Self, DepthPoseError> {
        decode_png(Cursor::new(bytes), Some((width, height)), depth_scale_m)
    }

    /// Reads a 16-bit PNG depth file (see [`DepthImage::from_png_bytes`]); the file is decoded
    /// as it is read, never held whole.
    ///
    /// # Errors
    /// [`DepthPoseError::Io`] when the file cannot be opened, else as [`DepthImage::from_png_bytes`].
    pub fn read_png(path: &Path, depth_scale_m: f64) -> Result<Self, DepthPoseError> {
        decode_png(open(path)?, None, depth_scale_m)
    }

    /// Reads a 16-bit PNG depth file that must be `width` × `height` pixels (see
    /// [`DepthImage::from_png_bytes_sized`]).
    ///
    /// # Errors
    /// [`DepthPoseError::Io`] when the file cannot be opened, else as
    /// [`DepthImage::from_png_bytes_sized`].
    pub fn read_png_sized(
        path: &Path,
        width: u32,
        height: u32,
        depth_scale_m: f64,
    ) -> Result<Self, DepthPoseError> {
        decode_png(open(path)?, Some((width, height)), depth_scale_m)
    }

    /// Reads a raw Z16 file (see [`DepthImage::from_z16_bytes`]).
    ///
    /// # Errors
    /// [`DepthPoseError::Io`] when the file cannot be read, else as [`DepthImage::from_z16_bytes`].
    pub fn read_z16(
        path: &Path,
        width: u32,
        height: u32,
        depth_scale_m: f64,
    ) -> Result<Self, DepthPoseError> {
        let io = |cause| DepthPoseError::Io {
            path: path.to_owned(),
            cause,
        };
        // A file of the wrong length is refused before it is read (it may be any size).
        let expected = 2 * width as usize * height as usize;
        let length = std::fs::metadata(path).map_err(io)?.len();
        let got_bytes = usize::try_from(length).unwrap_or(usize::MAX);
        if got_bytes != expected {
            return Err(DepthPoseError::Z16Length {
                width,
                height,
                expected_bytes: expected,
                got_bytes,
            });
        }
        let bytes = std::fs::read(path).map_err(io)?;
        Self::from_z16_bytes(width, height, &bytes, depth_scale_m)
    }

    /// Encodes the image as a 16-bit grayscale PNG (the depth scale is not stored).
    ///
    /// # Errors
    /// [`DepthPoseError::Png`] if the encoder fails.
    pub fn to_png_bytes(&self) -> Result<Vec<u8>, DepthPoseError> {
        let png_err = |e: png::EncodingError| DepthPoseError::Png {
            reason: e.to_string(),
        };
        let mut out = Vec::new();
        {
            let mut encoder = png::Encoder::new(&mut out, self.width, self.height);
            encoder.set_color(png::ColorType::Grayscale);
            encoder.set_depth(png::BitDepth::Sixteen);
            encoder.set_compression(png::Compression::Fast);
            let mut writer = encoder.write_header().map_err(png_err)?;
            let bytes: Vec<u8> = self.data.iter().flat_map(|v| v.to_be_bytes()).collect();
            writer.write_image_data(&bytes).map_err(png_err)?;
            writer.finish().map_err(png_err)?;
        }
        Ok(out)
    }

    /// Encodes the image as raw little-endian Z16.
    #[must_use]
    pub fn to_z16_bytes(&self) -> Vec<u8> {
        self.data.iter().flat_map(|v| v.to_le_bytes()).collect()
    }

    /// A borrowed view.
    #[must_use]
    pub fn view(&self) -> DepthView<'_> {
        DepthView {
            width: self.width,
            height: self.height,
            data: &self.data,
            depth_scale_m: self.depth_scale_m,
        }
    }

    /// Width in pixels.
    #[must_use]
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    #[must_use]
    pub fn height(&self) -> u32 {
        self.height
    }
}

/// The most pixels [`DepthImage::from_png_bytes`] and [`DepthImage::read_png`] accept when the
/// image size is not given: 4096 × 4096 (32 MiB decoded), beyond any depth camera's resolution
/// (RealSense D400: 1280 × 720).
pub const MAX_PNG_PIXELS: u64 = 4096 * 4096;

fn open(path: &Path) -> Result<BufReader<File>, DepthPoseError> {
    File::open(path)
        .map(BufReader::new)
        .map_err(|cause| DepthPoseError::Io {
            path: path.to_owned(),
            cause,
        })
}

/// Decodes a 16-bit grayscale PNG; the size its header declares is checked (against
/// `expected`, else against [`MAX_PNG_PIXELS`]) before the image buffer is allocated.
fn decode_png<R: BufRead + Seek>(
    input: R,
    expected: Option<(u32, u32)>,
    depth_scale_m: f64,
) -> Result<DepthImage, DepthPoseError> {
    check_scale(depth_scale_m)?;
    let png_err = |reason: String| DepthPoseError::Png { reason };
    let mut decoder = png::Decoder::new(input);
    decoder.set_transformations(png::Transformations::IDENTITY);
    let header = decoder
        .read_header_info()
        .map_err(|e| png_err(e.to_string()))?;
    let (declared_width, declared_height) = (header.width, header.height);
    match expected {
        Some((width, height)) if (declared_width, declared_height) != (width, height) => {
            return Err(DepthPoseError::SizeMismatch {
                width,
                height,
                depth_width: declared_width,
                depth_height: declared_height,
            });
        }
        None if u64::from(declared_width) * u64::from(declared_height) > MAX_PNG_PIXELS => {
            return Err(DepthPoseError::PngTooLarge {
                width: declared_width,
                height: declared_height,
                max_pixels: MAX_PNG_PIXELS,
            });
        }
        _ => {}
    }
    let mut reader = decoder.read_info().map_err(|e| png_err(e.to_string()))?;
    let (color, depth) = reader.output_color_type();
    if color != png::ColorType::Grayscale || depth != png::BitDepth::Sixteen {
        return Err(png_err(format!(
            "expected a 16-bit grayscale image, got {color:?} with {depth:?} bits per sample"
        )));
    }
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| png_err("image too large".to_owned()))?;
    let mut buf = vec![0; size];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| png_err(e.to_string()))?;
    let (width, height) = (info.width, info.height);
    if let Some((expected_width, expected_height)) = expected {
        // An animated PNG's first frame may be smaller than the declared canvas.
        if (width, height) != (expected_width, expected_height) {
            return Err(DepthPoseError::SizeMismatch {
                width: expected_width,
                height: expected_height,
                depth_width: width,
                depth_height: height,
            });
        }
    }
    let row_bytes = info.line_size;
    let mut data = Vec::with_capacity(width as usize * height as usize);
    for row in buf.chunks_exact(row_bytes).take(height as usize) {
        data.extend(
            row[..2 * width as usize]
                .chunks_exact(2)
                .map(|b| u16::from_be_bytes([b[0], b[1]])),
        );
    }
    DepthImage::try_new(width, height, data, depth_scale_m)
}

/// How the depth of a keypoint is taken from the pixels around it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PatchDepthSettings {
    /// Half-size of the square patch around the keypoint, pixels. Default 3 (a 7 × 7 patch,
    /// about 11 mm at 1 m with a D435 colour stream at 640 × 480). At most [`MAX_PATCH_RADIUS_PX`].
    pub patch_radius_px: u32,
    /// Raw depths outside `[min_depth_m, max_depth_m]` count as missing. Default 0.1 m.
    pub min_depth_m: f64,
    /// Default 6.0 m (beyond the D435's useful range for body tracking).
    pub max_depth_m: f64,
    /// Valid depths farther than this from the patch median are outliers (background seen
    /// past a limb's edge, flying pixels). Default 0.05 m (about a forearm's thickness).
    pub inlier_tolerance_m: f64,
    /// The fraction of the patch's pixels (those inside the image) that must be inliers,
    /// otherwise the depth is unknown. Default 0.3.
    pub min_inlier_fraction: f64,
}

impl Default for PatchDepthSettings {
    fn default() -> Self {
        Self {
            patch_radius_px: 3,
            min_depth_m: 0.1,
            max_depth_m: 6.0,
            inlier_tolerance_m: 0.05,
            min_inlier_fraction: 0.3,
        }
    }
}

impl PatchDepthSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`DepthPoseError::InvalidSetting`] naming the field.
    pub fn validate(&self) -> Result<(), DepthPoseError> {
        check_setting(
            "depth.patch_radius_px",
            f64::from(self.patch_radius_px),
            0.0,
            f64::from(MAX_PATCH_RADIUS_PX),
            "0..=7 pixels",
        )?;
        check_setting(
            "depth.min_depth_m",
            self.min_depth_m,
            0.0,
            100.0,
            "[0, 100] m",
        )?;
        check_setting(
            "depth.max_depth_m",
            self.max_depth_m,
            self.min_depth_m + 1e-6,
            100.0,
            "(min_depth_m, 100] m",
        )?;
        check_setting(
            "depth.inlier_tolerance_m",
            self.inlier_tolerance_m,
            1e-4,
            1.0,
            "[0.0001, 1] m",
        )?;
        check_setting(
            "depth.min_inlier_fraction",
            self.min_inlier_fraction,
            1e-6,
            1.0,
            "(0, 1]",
        )?;
        Ok(())
    }
}

/// Why a keypoint has no depth.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DepthMiss {
    /// The keypoint lies outside the depth image.
    OutsideImage,
    /// Too few pixels of the patch hold a depth that agrees with the patch median.
    TooFewValid {
        /// Inlier pixels found.
        inliers: u32,
        /// Inlier pixels required.
        required: u32,
    },
}

/// The robust depth (metres, the point's `z`) at a pixel: the mean of the patch's valid depths
/// that lie within [`PatchDepthSettings::inlier_tolerance_m`] of the patch median.
///
/// Zero (no data) and out-of-range depths are ignored; the median rejects a minority of
/// background or flying pixels, and the mean of the inliers averages sensor noise and the
/// 1 mm quantisation. No allocation.
///
/// # Errors
/// [`DepthMiss`] when the pixel is outside the image or too few pixels agree.
pub fn patch_depth_m(
    view: &DepthView<'_>,
    pixel: Point2<f64>,
    settings: &PatchDepthSettings,
) -> Result<f64, DepthMiss> {
    let cx = pixel.x.round();
    let cy = pixel.y.round();
    if !(cx >= 0.0 && cy >= 0.0 && cx < f64::from(view.width) && cy < f64::from(view.height)) {
        return Err(DepthMiss::OutsideImage);
    }
    // In range (checked above), so the casts are exact.
    let (cx, cy) = (cx as i64, cy as i64);
    let r = i64::from(settings.patch_radius_px.min(MAX_PATCH_RADIUS_PX));
    let scale = view.depth_scale_m;
    // Raw bounds of the valid range; raw 0 is always invalid.
    let lo = ((settings.min_depth_m / scale).ceil().max(1.0)).min(f64::from(u16::MAX)) as u16;
    let hi = (settings.max_depth_m / scale)
        .floor()
        .clamp(0.0, f64::from(u16::MAX)) as u16;
    let mut values = [0_u16; MAX_PATCH_PIXELS];
    let mut n_valid = 0;
    let mut n_inside = 0_u32;
    let (x0, x1) = ((cx - r).max(0), (cx + r).min(i64::from(view.width) - 1));
    let (y0, y1) = ((cy - r).max(0), (cy + r).min(i64::from(view.height) - 1));
    let w = view.width as usize;
    for y in y0..=y1 {
        let row = &view.data[y as usize * w..(y as usize + 1) * w];
        for &v in &row[x0 as usize..=x1 as usize] {
            n_inside += 1;
            if v >= lo && v <= hi {
                values[n_valid] = v;
                n_valid += 1;
            }
        }
    }
    let required = ((settings.min_inlier_fraction * f64::from(n_inside)).ceil() as u32).max(1);
    if n_valid == 0 {
        return Err(DepthMiss::TooFewValid {
            inliers: 0,
            required,
        });
    }
    let valid = &mut values[..n_valid];
    let mid = n_valid / 2;
    let (_, &mut median, _) = valid.select_nth_unstable(mid);
    let tol = settings.inlier_tolerance_m / scale;
    let mut sum = 0.0;
    let mut inliers = 0_u32;
    for &v in valid.iter() {
        if (f64::from(v) - f64::from(median)).abs() <= tol {
            sum += f64::from(v);
            inliers += 1;
        }
    }
    if inliers < required {
        return Err(DepthMiss::TooFewValid { inliers, required });
    }
    Ok(sum / f64::from(inliers) * scale)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(width: u32, height: u32, f: impl Fn(u32, u32) -> u16) -> DepthImage {
        let data = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| f(x, y))
            .collect();
        DepthImage::try_new(width, height, data, 0.001).unwrap()
    }

    #[test]
    fn zeros_and_a_minority_of_background_are_ignored() {
        // A 7x7 patch: 30 pixels at 1000 mm +- 2, 10 holes, 9 background pixels at 3000 mm.
        let img = image(20, 20, |x, y| {
            let i = (y % 7) * 7 + (x % 7);
            match (x, y) {
                (7..=13, 7..=13) if i % 5 == 0 => 0,
                (7..=13, 7..=9) if x > 11 => 3000,
                _ => 1000 + (x + y) as u16 % 3,
            }
        });
        let view = img.view();
        let d = patch_depth_m(
            &view,
            Point2::new(10.0, 10.0),
            &PatchDepthSettings::default(),
        )
        .unwrap();
        // Independent expectation: the mean of the foreground values in the patch.
        let mut sum = 0.0;
        let mut n = 0.0;
        for y in 7..=13 {
            for x in 7..=13 {
                let v = view.raw(x, y).unwrap();
                if v != 0 && v < 2000 {
                    sum += f64::from(v);
                    n += 1.0;
                }
            }
        }
        assert!((d - sum / n * 0.001).abs() < 1e-9, "{d}");
    }

    #[test]
    fn mostly_holes_is_unknown_not_a_guess() {
        let img = image(20, 20, |x, y| if x == 10 && y == 10 { 1000 } else { 0 });
        let r = patch_depth_m(
            &img.view(),
            Point2::new(10.2, 9.8),
            &PatchDepthSettings::default(),
        );
        assert_eq!(
            r,
            Err(DepthMiss::TooFewValid {
                inliers: 1,
                required: 15
            })
        );
        assert_eq!(
            patch_depth_m(
                &img.view(),
                Point2::new(-3.0, 5.0),
                &PatchDepthSettings::default()
            ),
            Err(DepthMiss::OutsideImage)
        );
        assert_eq!(
            patch_depth_m(
                &img.view(),
                Point2::new(f64::NAN, 5.0),
                &PatchDepthSettings::default()
            ),
            Err(DepthMiss::OutsideImage)
        );
    }

    #[test]
    fn out_of_range_depths_are_missing() {
        let img = image(9, 9, |_, _| 50); // 5 cm: below the 0.1 m minimum
        assert!(
            patch_depth_m(
                &img.view(),
                Point2::new(4.0, 4.0),
                &PatchDepthSettings::default()
            )
            .is_err()
        );
    }

    #[test]
    fn patch_is_clipped_at_the_border() {
        let img = image(10, 10, |_, _| 1234);
        let d = patch_depth_m(
            &img.view(),
            Point2::new(0.0, 9.0),
            &PatchDepthSettings::default(),
        )
        .unwrap();
        assert!((d - 1.234).abs() < 1e-12);
    }

    #[test]
    fn png_and_z16_round_trip() {
        let img = image(13, 7, |x, y| (x * 1000 + y * 7) as u16);
        let png = img.to_png_bytes().unwrap();
        assert_eq!(DepthImage::from_png_bytes(&png, 0.001).unwrap(), img);
        let raw = img.to_z16_bytes();
        assert_eq!(raw[0..2], [0, 0]);
        assert_eq!(u16::from_le_bytes([raw[2], raw[3]]), 1000);
        assert_eq!(DepthImage::from_z16_bytes(13, 7, &raw, 0.001).unwrap(), img);
    }

    #[test]
    fn bad_depth_inputs_are_errors() {
        assert!(matches!(
            DepthImage::from_z16_bytes(4, 4, &[0; 31], 0.001),
            Err(DepthPoseError::Z16Length { .. })
        ));
        assert!(DepthImage::from_png_bytes(b"not a png", 0.001).is_err());
        assert!(DepthImage::try_new(2, 2, vec![0; 4], 0.0).is_err());
        assert!(DepthImage::try_new(2, 2, vec![0; 4], f64::NAN).is_err());
        // An 8-bit PNG is refused with a message saying what is expected.
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, 2, 2);
            enc.set_color(png::ColorType::Grayscale);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc.write_header().unwrap();
            w.write_image_data(&[1, 2, 3, 4]).unwrap();
        }
        let e = DepthImage::from_png_bytes(&out, 0.001).unwrap_err();
        assert!(e.to_string().contains("16-bit grayscale"), "{e}");
    }

    /// CRC-32 (ISO 3309, the PNG chunk checksum), bit by bit: the test's own, not the decoder's.
    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = 0xFFFF_FFFF_u32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 == 1 {
                    (crc >> 1) ^ 0xEDB8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }

    /// The PNG signature and an IHDR chunk (16-bit grayscale) declaring `width` x `height`,
    /// and nothing else: a decoder that reads past the header fails on the missing IDAT.
    fn png_header_only(width: u32, height: u32) -> Vec<u8> {
        let mut ihdr = b"IHDR".to_vec();
        ihdr.extend(width.to_be_bytes());
        ihdr.extend(height.to_be_bytes());
        ihdr.extend([16, 0, 0, 0, 0]); // bit depth 16, grayscale, deflate, adaptive, no interlace
        let mut png = vec![0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1A, b'\n'];
        png.extend(13_u32.to_be_bytes());
        png.extend(&ihdr);
        png.extend(crc32(&ihdr).to_be_bytes());
        png
    }

    #[test]
    fn the_test_crc_is_the_published_one() {
        // The CRC-32 check value of "123456789" (the catalogue of parametrised CRCs, CRC-32/ISO-HDLC).
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn a_png_declaring_another_size_is_refused_from_its_header() {
        let png = png_header_only(20_000, 20_000);
        let e = DepthImage::from_png_bytes_sized(&png, 640, 480, 0.001).unwrap_err();
        assert!(
            matches!(
                e,
                DepthPoseError::SizeMismatch {
                    width: 640,
                    height: 480,
                    depth_width: 20_000,
                    depth_height: 20_000
                }
            ),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "depth image is 20000x20000 but the intrinsics describe 640x480"
        );
        // The header of the right size passes the check, and decoding then fails (no IDAT):
        // so the refusal above came from the header alone.
        let e = DepthImage::from_png_bytes_sized(&png_header_only(640, 480), 640, 480, 0.001)
            .unwrap_err();
        assert!(matches!(e, DepthPoseError::Png { .. }), "{e:?}");
        // Without a size, more than 4096 x 4096 pixels is refused from the header too.
        let e = DepthImage::from_png_bytes(&png, 0.001).unwrap_err();
        assert!(
            matches!(
                e,
                DepthPoseError::PngTooLarge {
                    width: 20_000,
                    height: 20_000,
                    max_pixels: 16_777_216
                }
            ),
            "{e:?}"
        );
        let e = DepthImage::from_png_bytes(&png_header_only(4096, 4097), 0.001).unwrap_err();
        assert!(matches!(e, DepthPoseError::PngTooLarge { .. }), "{e:?}");
        let e = DepthImage::from_png_bytes(&png_header_only(4096, 4096), 0.001).unwrap_err();
        assert!(matches!(e, DepthPoseError::Png { .. }), "{e:?}");
    }

    #[test]
    fn a_png_of_the_expected_size_decodes_and_of_another_size_does_not() {
        let img = image(3, 2, |x, y| (1000 + 10 * y + x) as u16);
        let png = img.to_png_bytes().unwrap();
        assert_eq!(
            DepthImage::from_png_bytes_sized(&png, 3, 2, 0.001).unwrap(),
            img
        );
        let e = DepthImage::from_png_bytes_sized(&png, 2, 3, 0.001).unwrap_err();
        assert_eq!(
            e.to_string(),
            "depth image is 3x2 but the intrinsics describe 2x3"
        );
        // From a file, streamed; a missing file names itself.
        let path =
            std::env::temp_dir().join(format!("depth-pose-{}-sized.png", std::process::id()));
        std::fs::write(&path, &png).unwrap();
        assert_eq!(DepthImage::read_png_sized(&path, 3, 2, 0.001).unwrap(), img);
        assert!(matches!(
            DepthImage::read_png_sized(&path, 640, 480, 0.001),
            Err(DepthPoseError::SizeMismatch {
                depth_width: 3,
                depth_height: 2,
                ..
            })
        ));
        // A raw file of the wrong length is refused before it is read.
        let e = DepthImage::read_z16(&path, 640, 480, 0.001).unwrap_err();
        assert!(
            matches!(
                e,
                DepthPoseError::Z16Length {
                    expected_bytes: 614_400,
                    got_bytes,
                    ..
                } if got_bytes == png.len()
            ),
            "{e:?}"
        );
        std::fs::remove_file(&path).unwrap();
        let e = DepthImage::read_png_sized(&path, 3, 2, 0.001).unwrap_err();
        assert!(e.to_string().contains(&*path.to_string_lossy()), "{e}");
    }
}

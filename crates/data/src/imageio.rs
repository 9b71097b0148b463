//! Image encodings of the release: uint16 millimetre depth PNGs, binary masks stored as JPEG or
//! PNG (read as grayscale, foreground `> 127`), RGB colour JPEGs. Row-major pixels, index `v * width + u`.

use std::path::Path;

use image::codecs::jpeg::JpegEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{DynamicImage, ExtendedColorType, ImageEncoder, ImageFormat};

use crate::error::{DataError, Result, read_bytes};

/// Registered depth in millimetres (`0` = no measurement).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DepthImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Depth per pixel, mm, row-major.
    pub data: Vec<u16>,
}

/// A binary mask (true = foreground).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mask {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Foreground flag per pixel, row-major.
    pub data: Vec<bool>,
}

impl Mask {
    /// Number of foreground pixels.
    pub fn count(&self) -> usize {
        self.data.iter().filter(|&&b| b).count()
    }
}

/// An 8-bit RGB image.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ColorImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Interleaved RGB, `3 * (v * width + u) + c`.
    pub data: Vec<u8>,
}

impl ColorImage {
    /// The colour of pixel index `i = v * width + u`.
    pub fn pixel(&self, i: usize) -> [u8; 3] {
        [self.data[3 * i], self.data[3 * i + 1], self.data[3 * i + 2]]
    }
}

/// Image container of a mask file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MaskFormat {
    /// Lossless 8-bit grayscale PNG (0 / 255).
    Png,
    /// Grayscale JPEG (the release's `.jpg` masks, lossy edges).
    Jpeg,
}

impl MaskFormat {
    /// The format a file name asks for: `.png` → PNG, anything else → JPEG.
    pub fn from_path(path: &Path) -> MaskFormat {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("png") => MaskFormat::Png,
            _ => MaskFormat::Jpeg,
        }
    }
}

/// JPEG quality used for colour images and JPEG masks.
pub const JPEG_QUALITY: u8 = 95;

fn check_len(n: usize, width: u32, height: u32, per_pixel: usize, what: &str) -> Result<()> {
    let want = width as usize * height as usize * per_pixel;
    if n != want || width == 0 || height == 0 {
        return Err(DataError::Invalid(format!(
            "{what}: {n} values for a {width}×{height} image (want {want}, non-empty)"
        )));
    }
    Ok(())
}

/// Encodes depth (mm) as a 16-bit grayscale PNG.
pub fn encode_depth_png(width: u32, height: u32, depth_mm: &[u16]) -> Result<Vec<u8>> {
    check_len(depth_mm.len(), width, height, 1, "depth")?;
    let mut bytes = vec![0u8; 2 * depth_mm.len()];
    for (b, d) in bytes.chunks_exact_mut(2).zip(depth_mm) {
        b.copy_from_slice(&d.to_ne_bytes());
    }
    let mut out = Vec::new();
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Adaptive)
        .write_image(&bytes, width, height, ExtendedColorType::L16)
        .map_err(|e| DataError::Invalid(format!("depth PNG encoding: {e}")))?;
    Ok(out)
}

/// Encodes a binary mask (foreground 255, background 0) as PNG or JPEG.
pub fn encode_mask(width: u32, height: u32, mask: &[bool], format: MaskFormat) -> Result<Vec<u8>> {
    check_len(mask.len(), width, height, 1, "mask")?;
    let gray: Vec<u8> = mask.iter().map(|&b| if b { 255 } else { 0 }).collect();
    let mut out = Vec::new();
    let r = match format {
        MaskFormat::Png => {
            PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Adaptive)
                .write_image(&gray, width, height, ExtendedColorType::L8)
        }
        MaskFormat::Jpeg => JpegEncoder::new_with_quality(&mut out, JPEG_QUALITY).write_image(
            &gray,
            width,
            height,
            ExtendedColorType::L8,
        ),
    };
    r.map_err(|e| DataError::Invalid(format!("mask encoding: {e}")))?;
    Ok(out)
}

/// Encodes interleaved RGB as a JPEG (the release's `k{k}.color.jpg`).
pub fn encode_color_jpeg(width: u32, height: u32, rgb: &[u8]) -> Result<Vec<u8>> {
    check_len(rgb.len(), width, height, 3, "colour image")?;
    let mut out = Vec::new();
    JpegEncoder::new_with_quality(&mut out, JPEG_QUALITY)
        .write_image(rgb, width, height, ExtendedColorType::Rgb8)
        .map_err(|e| DataError::Invalid(format!("colour JPEG encoding: {e}")))?;
    Ok(out)
}

/// Most pixels an image of the release may have (Kinect colour is 2048×1536 ≈ 3.1 million;
/// 4× that leaves room for other sensors). Checked from the header before pixels are decoded.
pub const MAX_PIXELS: u64 = 1 << 24;

/// Refuses a file whose end is missing: a JPEG must end with its end-of-image marker (`FF D9`,
/// trailing zero padding allowed) and a PNG with its `IEND` chunk. Decoders fill a cut-off
/// image with grey or zeros without complaint (a JPEG mask cut in half then reads as half
/// person), so truncation has to be detected from the container.
pub fn check_complete(path: &Path, bytes: &[u8], format: ImageFormat) -> Result<()> {
    match format {
        ImageFormat::Jpeg => {
            let end = bytes.iter().rposition(|&b| b != 0).map_or(0, |i| i + 1);
            if end < 4 || bytes[end - 2..end] != [0xFF, 0xD9] {
                return Err(DataError::image(
                    path,
                    format!(
                        "truncated JPEG: no end-of-image marker (FF D9) after {} bytes",
                        bytes.len()
                    ),
                ));
            }
        }
        ImageFormat::Png => {
            const IEND: [u8; 12] = [0, 0, 0, 0, b'I', b'E', b'N', b'D', 0xAE, 0x42, 0x60, 0x82];
            if bytes.len() < 12 || bytes[bytes.len() - 12..] != IEND {
                return Err(DataError::image(
                    path,
                    format!("truncated PNG: no IEND chunk at the end of its {} bytes", bytes.len()),
                ));
            }
        }
        _ => {}
    }
    Ok(())
}

fn decode(path: &Path, bytes: &[u8]) -> Result<DynamicImage> {
    let format = image::guess_format(bytes).map_err(|e| DataError::image(path, e.to_string()))?;
    if !matches!(format, ImageFormat::Png | ImageFormat::Jpeg) {
        return Err(DataError::image(path, format!("unsupported image format {format:?}")));
    }
    check_complete(path, bytes, format)?;
    let mut reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(512 << 20);
    reader.limits(limits);
    let (w, h) = image::ImageReader::with_format(std::io::Cursor::new(bytes), format)
        .into_dimensions()
        .map_err(|e| DataError::image(path, e.to_string()))?;
    if w == 0 || h == 0 || w as u64 * h as u64 > MAX_PIXELS {
        return Err(DataError::image(
            path,
            format!("header declares {w}×{h} pixels (at most {MAX_PIXELS}, non-empty)"),
        ));
    }
    reader.decode().map_err(|e| DataError::image(path, e.to_string()))
}

/// Decodes a depth PNG (must be 16-bit single-channel); `path` names the file in errors.
pub fn decode_depth(path: &Path, bytes: &[u8]) -> Result<DepthImage> {
    match decode(path, bytes)? {
        DynamicImage::ImageLuma16(img) => {
            let (width, height) = img.dimensions();
            Ok(DepthImage { width, height, data: img.into_raw() })
        }
        other => Err(DataError::image(
            path,
            format!("depth must be a 16-bit grayscale PNG, found {:?}", other.color()),
        )),
    }
}

/// Decodes a mask (JPEG or PNG, grayscale or RGB → grayscale), foreground = value `> 127`.
pub fn decode_mask(path: &Path, bytes: &[u8]) -> Result<Mask> {
    let img = decode(path, bytes)?;
    let gray = match img {
        DynamicImage::ImageLuma8(g) => g,
        other => other.to_luma8(),
    };
    let (width, height) = gray.dimensions();
    Ok(Mask { width, height, data: gray.into_raw().into_iter().map(|v| v > 127).collect() })
}

/// Decodes a colour image (JPEG or PNG) to 8-bit RGB.
pub fn decode_color(path: &Path, bytes: &[u8]) -> Result<ColorImage> {
    let img = decode(path, bytes)?;
    let rgb = match img {
        DynamicImage::ImageRgb8(c) => c,
        other => other.to_rgb8(),
    };
    let (width, height) = rgb.dimensions();
    Ok(ColorImage { width, height, data: rgb.into_raw() })
}

/// Reads and decodes a depth PNG.
pub fn read_depth(path: &Path) -> Result<DepthImage> {
    decode_depth(path, &read_bytes(path)?)
}
/// Reads and decodes a mask file.
pub fn read_mask(path: &Path) -> Result<Mask> {
    decode_mask(path, &read_bytes(path)?)
}
/// Reads and decodes a colour image.
pub fn read_color(path: &Path) -> Result<ColorImage> {
    decode_color(path, &read_bytes(path)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_round_trip_is_exact_and_16_bit() {
        let (w, h) = (7u32, 5u32);
        let d: Vec<u16> = (0..w * h).map(|i| (i * 1871 % 65535) as u16).collect();
        let png = encode_depth_png(w, h, &d).unwrap();
        // PNG IHDR: bit depth 16, colour type 0 (grayscale).
        assert_eq!(&png[1..4], b"PNG");
        assert_eq!((png[24], png[25]), (16, 0));
        let back = decode_depth(Path::new("d.png"), &png).unwrap();
        assert_eq!(back, DepthImage { width: w, height: h, data: d });
    }

    #[test]
    fn masks_png_exact_jpeg_close() {
        let (w, h) = (32u32, 24u32);
        let m: Vec<bool> =
            (0..w * h).map(|i| (i % w) > 10 && (i / w) > 6 && (i / w) < 18).collect();
        let png = encode_mask(w, h, &m, MaskFormat::Png).unwrap();
        assert_eq!(decode_mask(Path::new("m.png"), &png).unwrap().data, m);
        let jpg = encode_mask(w, h, &m, MaskFormat::Jpeg).unwrap();
        let back = decode_mask(Path::new("m.jpg"), &jpg).unwrap();
        let wrong = back.data.iter().zip(&m).filter(|(a, b)| a != b).count();
        assert!(wrong <= 8, "{wrong} pixels differ after JPEG");
    }

    #[test]
    fn rgb_png_mask_becomes_grayscale() {
        let (w, h) = (4u32, 2u32);
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        rgb[0..3].copy_from_slice(&[255, 255, 255]);
        rgb[3..6].copy_from_slice(&[200, 200, 200]);
        rgb[6..9].copy_from_slice(&[60, 60, 60]);
        let mut out = Vec::new();
        PngEncoder::new(&mut out).write_image(&rgb, w, h, ExtendedColorType::Rgb8).unwrap();
        let m = decode_mask(Path::new("m.png"), &out).unwrap();
        assert_eq!(&m.data[..4], &[true, true, false, false]);
    }

    #[test]
    fn bad_images_name_the_file() {
        let e = decode_mask(Path::new("/x/k0.person_mask.jpg"), b"garbage").unwrap_err();
        assert!(e.to_string().contains("/x/k0.person_mask.jpg"), "{e}");
        let png8 = encode_mask(2, 2, &[true; 4], MaskFormat::Png).unwrap();
        let e = decode_depth(Path::new("k0.depth.png"), &png8).unwrap_err();
        assert!(e.to_string().contains("16-bit"), "{e}");
        let jpg = encode_color_jpeg(16, 16, &[128; 16 * 16 * 3]).unwrap();
        let e = decode_color(Path::new("t.jpg"), &jpg[..jpg.len() / 2]).unwrap_err();
        assert!(e.to_string().contains("truncated JPEG"), "{e}");
        // A mask cut in half (the decoder alone would fill the rest without complaint).
        let m = encode_mask(16, 16, &[false; 256], MaskFormat::Jpeg).unwrap();
        let e = decode_mask(Path::new("m.jpg"), &m[..m.len() - 2]).unwrap_err();
        assert!(e.to_string().contains("truncated"), "{e}");
        let mut padded = m.clone();
        padded.extend_from_slice(&[0, 0]);
        assert!(decode_mask(Path::new("m.jpg"), &padded).is_ok(), "zero padding is fine");
        let e = decode_mask(Path::new("m.png"), &png8[..png8.len() - 1]).unwrap_err();
        assert!(e.to_string().contains("truncated PNG"), "{e}");
        assert!(encode_depth_png(3, 3, &[0; 8]).is_err());
    }
}

//! PNG previews of depth and label images, coloured so a person can read them at a glance:
//! depth with a perceptual ramp (near = warm, far = cool, no depth = black), labels with one
//! fixed colour per BodyPix part (torso_back green, arms blue/purple, head orange, background
//! dark grey).

use super::frames::RecordingError;
use std::io::BufWriter;
use std::path::Path;

/// Colour of depth `d` (mm) on a near..far ramp; black for no depth.
fn depth_colour(d: u16, near_mm: u16, far_mm: u16) -> [u8; 3] {
    if d == 0 {
        return [0, 0, 0];
    }
    let t = ((d.clamp(near_mm, far_mm) - near_mm) as f32 / (far_mm - near_mm).max(1) as f32).clamp(0.0, 1.0);
    // A short piecewise ramp: yellow → red → purple → blue.
    let stops = [[255.0, 230.0, 80.0], [230.0, 60.0, 40.0], [140.0, 40.0, 160.0], [30.0, 60.0, 200.0]];
    let x = t * (stops.len() - 1) as f32;
    let (i, f) = ((x as usize).min(stops.len() - 2), x - (x as usize).min(stops.len() - 2) as f32);
    let c = |k: usize| (stops[i][k] * (1.0 - f) + stops[i + 1][k] * f) as u8;
    [c(0), c(1), c(2)]
}

/// RGB preview of a depth image (row-major, mm units).
pub fn depth_preview_rgb(depth: &[u16], near_mm: u16, far_mm: u16) -> Vec<u8> {
    depth.iter().flat_map(|&d| depth_colour(d, near_mm, far_mm)).collect()
}

/// Colour of a BodyPix part id (−1 = background).
pub fn label_colour(label: i8) -> [u8; 3] {
    match label {
        13 => [60, 200, 90],       // torso_back
        12 => [150, 230, 120],     // torso_front
        0 | 1 => [250, 150, 40],   // face
        2..=5 => [70, 110, 230],   // upper arms
        6..=11 => [150, 90, 220],  // lower arms, hands
        14..=23 => [200, 200, 60], // legs, feet
        _ => [40, 40, 40],         // background, robot, unknown
    }
}

/// RGB preview of a label image.
pub fn label_preview_rgb(labels: &[i8]) -> Vec<u8> {
    labels.iter().flat_map(|&l| label_colour(l)).collect()
}

/// Writes an 8-bit RGB PNG.
pub fn write_png_rgb(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), RecordingError> {
    let io = |source| RecordingError::Io { path: path.to_path_buf(), source };
    if rgb.len() != (width * height * 3) as usize {
        return Err(RecordingError::Format {
            path: path.to_path_buf(),
            what: "RGB buffer size does not match the image size".into(),
        });
    }
    let file = std::fs::File::create(path).map_err(io)?;
    let mut enc = png::Encoder::new(BufWriter::new(file), width, height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc
        .write_header()
        .map_err(|e| RecordingError::Format { path: path.to_path_buf(), what: format!("PNG header: {e}") })?;
    w.write_image_data(rgb)
        .map_err(|e| RecordingError::Format { path: path.to_path_buf(), what: format!("PNG data: {e}") })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn previews_have_one_pixel_per_input_and_distinct_colours() {
        let d = depth_preview_rgb(&[0, 500, 1000, 2000], 500, 2000);
        assert_eq!(d.len(), 12);
        assert_eq!(&d[0..3], &[0, 0, 0]);
        assert_ne!(&d[3..6], &d[9..12]);
        let l = label_preview_rgb(&[13, -1, 3]);
        assert_eq!(&l[0..3], &label_colour(13));
        assert_ne!(label_colour(13), label_colour(-1));
    }

    #[test]
    fn writes_a_png_that_starts_with_the_signature() {
        let p = std::env::temp_dir().join(format!("strokerd-preview-{}.png", std::process::id()));
        write_png_rgb(&p, 2, 1, &[255, 0, 0, 0, 255, 0]).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let _ = std::fs::remove_file(&p);
        assert!(write_png_rgb(&p, 2, 2, &[0; 6]).is_err());
    }
}

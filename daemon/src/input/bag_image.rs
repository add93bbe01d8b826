//! sensor_msgs/Image payloads copied into caller-owned buffers: the depth (Z16 as "mono16" or
//! "16UC1") and colour ("rgb8", "bgr8", "rgba8", "bgra8") encodings librealsense records. No
//! allocation: the replay's decoder thread reuses one buffer per stream.

use super::ros_msg::Image;

/// Checks that `img` is `w` x `h` (neither 0) with rows of at least `bpp` x `w` bytes, all
/// present. A caller that passes this may size a `w` x `h` buffer: it is no larger than the
/// image's own data, so a hostile header cannot ask for more memory than the file holds.
pub(crate) fn check_layout(img: &Image<'_>, w: u32, h: u32, bpp: u64) -> Result<(), String> {
    if img.width == 0 || img.height == 0 {
        return Err(format!("image is {}x{}: width and height must be at least 1", img.width, img.height));
    }
    if (img.width, img.height) != (w, h) {
        return Err(format!("image is {}x{}, the stream is {w}x{h}", img.width, img.height));
    }
    let need = img.step as u64 * h as u64;
    if (img.step as u64) < bpp * w as u64 || (img.data.len() as u64) < need {
        return Err(format!(
            "{}x{} {} image with step {} needs {need} data bytes, has {} (step must be >= {bpp} x width)",
            img.width,
            img.height,
            img.encoding,
            img.step,
            img.data.len()
        ));
    }
    Ok(())
}

/// Copies a depth image into `out` (w x h raw depth units, row-major).
pub(crate) fn depth_into(img: &Image<'_>, w: u32, h: u32, out: &mut [u16]) -> Result<(), String> {
    if img.encoding != "mono16" && img.encoding != "16UC1" {
        return Err(format!("encoding {:?}, expected mono16 or 16UC1", img.encoding));
    }
    check_layout(img, w, h, 2)?;
    if out.len() != w as usize * h as usize {
        return Err(format!("depth buffer holds {} pixels, the image {}", out.len(), w * h));
    }
    let big = img.is_bigendian != 0;
    for (row, dst) in img.data.chunks_exact(img.step as usize).zip(out.chunks_exact_mut(w as usize)) {
        for (px, d) in row[..2 * w as usize].chunks_exact(2).zip(dst) {
            let b = [px[0], px[1]];
            *d = if big { u16::from_be_bytes(b) } else { u16::from_le_bytes(b) };
        }
    }
    Ok(())
}

/// Byte offsets of R, G, B within a pixel, and the pixel's size, for a colour encoding.
fn colour_layout(encoding: &str) -> Option<([usize; 3], usize)> {
    match encoding {
        "rgb8" => Some(([0, 1, 2], 3)),
        "bgr8" => Some(([2, 1, 0], 3)),
        "rgba8" => Some(([0, 1, 2], 4)),
        "bgra8" => Some(([2, 1, 0], 4)),
        _ => None,
    }
}

/// True for the colour encodings [`rgb_into`] converts.
pub(crate) fn is_colour_encoding(encoding: &str) -> bool {
    colour_layout(encoding).is_some()
}

/// Copies a colour image into `out` as RGB8 (w x h x 3, row-major).
pub(crate) fn rgb_into(img: &Image<'_>, w: u32, h: u32, out: &mut [u8]) -> Result<(), String> {
    let ([r, g, b], bpp) = colour_layout(&img.encoding)
        .ok_or_else(|| format!("encoding {:?}, expected rgb8, bgr8, rgba8 or bgra8", img.encoding))?;
    check_layout(img, w, h, bpp as u64)?;
    if out.len() != 3 * w as usize * h as usize {
        return Err(format!("colour buffer holds {} bytes, the image needs {}", out.len(), 3 * w * h));
    }
    for (row, dst) in img.data.chunks_exact(img.step as usize).zip(out.chunks_exact_mut(3 * w as usize)) {
        for (px, d) in row[..bpp * w as usize].chunks_exact(bpp).zip(dst.chunks_exact_mut(3)) {
            d.copy_from_slice(&[px[r], px[g], px[b]]);
        }
    }
    Ok(())
}

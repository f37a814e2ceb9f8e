//! Portable float maps (PFM): colour and greyscale, either byte order, read and
//! written without a library.

use std::path::Path;

use super::{check_texels, read_file, Image, Texels};
use crate::math::Rgb;
use crate::{Error, Result};

pub(super) fn encode_pfm(img: &Image) -> Vec<u8> {
    let header = format!("PF\n{} {}\n-1.0\n", img.width, img.height);
    let mut out = Vec::with_capacity(header.len() + img.data.len() * 12);
    out.extend_from_slice(header.as_bytes());
    for row in img.data.chunks_exact(img.width).rev() {
        for p in row {
            for c in p.to_array() {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    out
}

/// Reads a PFM file: colour (`PF`) and greyscale (`Pf`), little- or big-endian
/// as the sign of the scale line says (negative = little-endian). Rows are
/// stored bottom row first as PFM defines and returned top row first; the
/// magnitude of the scale is ignored. Malformed input is [`Error::Image`] with
/// the path and what is wrong.
pub fn read_pfm(path: &Path) -> Result<Image> {
    let img = decode_pfm(&read_file(path)?, path)?;
    check_texels(&img, path, Texels::Finite)?;
    Ok(img)
}

/// Decodes PFM bytes like [`read_pfm`] (without its check of the values); `name`
/// is used in error messages. Never panics, and never allocates more than the
/// bytes present justify.
pub fn decode_pfm(bytes: &[u8], name: &Path) -> Result<Image> {
    let err = |msg: String| Error::image(name, format!("invalid PFM: {msg}"));
    let mut pos = 0usize;
    // Reads the next whitespace-separated header token (at most 32 bytes).
    let mut token = |what: &str| -> Result<String> {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
            if pos - start > 32 {
                return Err(err(format!("{what} is too long")));
            }
        }
        if start == pos {
            return Err(err(format!("file ends before the {what}")));
        }
        std::str::from_utf8(&bytes[start..pos])
            .map(str::to_owned)
            .map_err(|_| err(format!("{what} is not text")))
    };

    // What a file that is not a PFM holds is named by its kind, never echoed.
    let not_pfm = || {
        Error::image(
            name,
            format!(
                "not a PFM file (it does not start with 'PF' or 'Pf'; it looks like {})",
                super::content_kind(bytes)
            ),
        )
    };
    let magic = token("magic number").map_err(|_| not_pfm())?;
    let channels = match magic.as_str() {
        "PF" => 3usize,
        "Pf" => 1usize,
        _ => return Err(not_pfm()),
    };
    let mut dim = |what: &str| -> Result<usize> {
        let t = token(what)?;
        match t.parse::<usize>() {
            Ok(0) => Err(err(format!("{what} is 0"))),
            Ok(v) => Ok(v),
            Err(_) => Err(err(format!(
                "{what}{} is not a positive integer",
                super::excerpt(&t)
            ))),
        }
    };
    let width = dim("width")?;
    let height = dim("height")?;
    let scale_text = token("scale")?;
    let scale: f32 = scale_text
        .parse()
        .ok()
        .filter(|s: &f32| s.is_finite() && *s != 0.0)
        .ok_or_else(|| {
            err(format!(
                "scale{} is not a finite non-zero number",
                super::excerpt(&scale_text)
            ))
        })?;
    let little_endian = scale < 0.0;
    // Exactly one whitespace byte separates the header from the data.
    match bytes.get(pos) {
        Some(b) if b.is_ascii_whitespace() => pos += 1,
        _ => return Err(err("no whitespace after the scale".into())),
    }
    let data = &bytes[pos..];
    let needed = width
        .checked_mul(height)
        .and_then(|n| n.checked_mul(channels))
        .and_then(|n| n.checked_mul(4))
        .ok_or_else(|| err(format!("dimensions {width}x{height} are too large")))?;
    if data.len() != needed {
        return Err(err(format!(
            "a {width}x{height} {} image needs {needed} bytes of data, the file has {}",
            if channels == 3 { "colour" } else { "greyscale" },
            data.len()
        )));
    }

    super::check_pixel_count(width, height, name)?;
    let mut img = Image::new(width, height);
    let mut samples = data.chunks_exact(4).map(|b| {
        let b = [b[0], b[1], b[2], b[3]];
        if little_endian {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        }
    });
    for file_row in 0..height {
        let y = height - 1 - file_row;
        for p in &mut img.data[y * width..(y + 1) * width] {
            *p = if channels == 3 {
                // Lengths were checked above, so the iterator cannot run dry.
                let r = samples.next().unwrap_or(0.0);
                let g = samples.next().unwrap_or(0.0);
                let b = samples.next().unwrap_or(0.0);
                Rgb::new(r, g, b)
            } else {
                Rgb::splat(samples.next().unwrap_or(0.0))
            };
        }
    }
    Ok(img)
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{assert_bit_equal, temp_dir, test_image};
    use super::super::{encode, read_image, write_image, ImageFormat};
    use super::*;
    use std::fs;

    #[test]
    fn pfm_round_trip_is_exact() {
        let dir = temp_dir("pfm");
        let path = dir.join("a.pfm");
        let img = test_image();
        write_image(&path, &img).unwrap();
        assert_bit_equal(&read_pfm(&path).unwrap(), &img);
        assert_bit_equal(&read_image(&path).unwrap(), &img);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn pfm_layout_is_bottom_row_first_little_endian() {
        let img = test_image();
        let bytes = encode(&img, ImageFormat::Pfm).unwrap();
        let header = b"PF\n7 3\n-1.0\n";
        assert_eq!(&bytes[..header.len()], header);
        assert_eq!(bytes.len(), header.len() + 7 * 3 * 12);
        let first = f32::from_le_bytes(bytes[header.len()..header.len() + 4].try_into().unwrap());
        assert_eq!(first.to_bits(), img.get(0, 2).x.to_bits());
    }

    #[test]
    fn pfm_decodes_big_endian_greyscale() {
        // 2x2 greyscale, big-endian (positive scale), bottom row first.
        let mut bytes = b"Pf\n2 2\n1.0\n".to_vec();
        for v in [1.0f32, 2.0, 3.0, 4.0] {
            bytes.extend_from_slice(&v.to_be_bytes());
        }
        let img = decode_pfm(&bytes, Path::new("g.pfm")).unwrap();
        assert_eq!((img.width, img.height), (2, 2));
        assert_eq!(img.get(0, 0), Rgb::splat(3.0));
        assert_eq!(img.get(1, 0), Rgb::splat(4.0));
        assert_eq!(img.get(0, 1), Rgb::splat(1.0));
        assert_eq!(img.get(1, 1), Rgb::splat(2.0));
    }

    #[test]
    fn pfm_rejects_malformed_input() {
        let name = Path::new("bad.pfm");
        let good = encode(&test_image(), ImageFormat::Pfm).unwrap();
        let cases: Vec<(&str, Vec<u8>)> = vec![
            ("empty", Vec::new()),
            ("truncated data", good[..good.len() - 5].to_vec()),
            ("truncated header", b"PF\n7 3".to_vec()),
            ("extra data", [good.as_slice(), &[0u8; 4]].concat()),
            (
                "garbage",
                (0..200u32).map(|i| (i * 7919 % 251) as u8).collect(),
            ),
            ("wrong magic", b"P6\n1 1\n255\n\0\0\0".to_vec()),
            ("huge", b"PF\n100000 100000\n-1\n".to_vec()),
            (
                "overflow",
                b"PF\n18446744073709551615 18446744073709551615\n-1\n".to_vec(),
            ),
            (
                "negative width",
                b"PF\n-2 1\n-1\n\0\0\0\0\0\0\0\0\0\0\0\0".to_vec(),
            ),
            (
                "negative height",
                b"PF\n1 -1\n-1\n\0\0\0\0\0\0\0\0\0\0\0\0".to_vec(),
            ),
            ("zero", b"PF\n0 1\n-1\n".to_vec()),
            (
                "bad scale",
                b"PF\n1 1\nabc\n\0\0\0\0\0\0\0\0\0\0\0\0".to_vec(),
            ),
            (
                "zero scale",
                b"PF\n1 1\n0\n\0\0\0\0\0\0\0\0\0\0\0\0".to_vec(),
            ),
            (
                "nan scale",
                b"PF\n1 1\nNaN\n\0\0\0\0\0\0\0\0\0\0\0\0".to_vec(),
            ),
        ];
        for (what, bytes) in cases {
            match decode_pfm(&bytes, name) {
                Err(e @ Error::Image { .. }) => {
                    let e = e.to_string();
                    assert!(e.contains("bad.pfm"), "{what}: {e}");
                    // Nothing of the file beyond a short printable excerpt.
                    assert!(e.len() < 200 && e.is_ascii(), "{what}: {e}");
                    assert!(!e.contains("P6"), "{what}: {e}");
                }
                other => panic!("{what}: expected an image error, got {other:?}"),
            }
        }
        // Every prefix of a valid file is rejected without panicking.
        for n in 0..good.len() {
            assert!(decode_pfm(&good[..n], name).is_err(), "prefix {n}");
        }
    }
}

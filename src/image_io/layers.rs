//! Images with extra per-pixel outputs ([`Layer`]s, the output variables): channels of
//! one EXR file, or sibling files in the formats without layers.

use std::path::{Path, PathBuf};

use super::{exr, write_image, Image, ImageFormat, Layer};
use crate::Result;

/// The file a layer goes to beside the image `path` in formats without layers:
/// `out.png` gives `out.albedo.png`.
pub fn sibling_path(path: &Path, layer: &str) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}.{layer}.{}", ext.to_string_lossy()),
        None => format!("{stem}.{layer}"),
    };
    path.with_file_name(name)
}

/// Writes the image with extra layers: in an EXR file as channels `NAME.C` beside `R`,
/// `G`, `B` (one part, as other renderers write their AOVs); in the other formats as
/// sibling files ([`sibling_path`]), PNG showing normals mapped to [0, 1]. Returns the
/// files written. Each file is written atomically ([`write_image`]).
pub fn write_image_with_layers(path: &Path, img: &Image, layers: &[Layer]) -> Result<Vec<PathBuf>> {
    let format = ImageFormat::from_path(path)?;
    if layers.is_empty() {
        write_image(path, img)?;
        return Ok(vec![path.to_path_buf()]);
    }
    if format == ImageFormat::Exr {
        img.check_len(path)?;
        let bytes = exr::encode_exr_layers(img, layers, path)?;
        crate::fs::write_file_atomic(path, &bytes)?;
        return Ok(vec![path.to_path_buf()]);
    }
    let mut written = Vec::new();
    for layer in layers {
        let sibling = sibling_path(path, &layer.name);
        write_image(&sibling, &layer.to_image(format == ImageFormat::Png))?;
        written.push(sibling);
    }
    write_image(path, img)?;
    written.insert(0, path.to_path_buf());
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::super::exr::read_exr;
    use super::super::test_support::{temp_dir, test_image};
    use super::super::{read_exr_channels, read_pfm};
    use super::*;
    use crate::math::Rgb;
    use std::fs;

    #[test]
    fn layers_go_beside_the_image_or_into_the_exr() {
        assert_eq!(
            sibling_path(Path::new("dir/out.png"), "albedo"),
            Path::new("dir/out.albedo.png")
        );
        let dir = temp_dir("layers");
        let img = test_image();
        let n = img.data.len();
        let layer = Layer {
            name: "depth".into(),
            channels: vec!["Z".into()],
            width: img.width,
            height: img.height,
            data: (0..n).map(|i| i as f32).collect(),
        };
        let exr = dir.join("a.exr");
        assert_eq!(
            write_image_with_layers(&exr, &img, std::slice::from_ref(&layer)).unwrap(),
            std::slice::from_ref(&exr)
        );
        assert_eq!(read_exr(&exr).unwrap(), img);
        let (_, _, channels) = read_exr_channels(&exr).unwrap();
        let depth = &channels.iter().find(|(c, _)| c == "depth.Z").unwrap().1;
        assert_eq!(depth, &layer.data);
        let pfm = dir.join("a.pfm");
        let written = write_image_with_layers(&pfm, &img, std::slice::from_ref(&layer)).unwrap();
        assert_eq!(written, [pfm.clone(), dir.join("a.depth.pfm")]);
        assert_eq!(
            read_pfm(&dir.join("a.depth.pfm")).unwrap().data[3],
            Rgb::splat(3.0)
        );
        // A layer of another size is refused, and nothing is left.
        let bad = Layer { width: 1, ..layer };
        assert!(write_image_with_layers(&dir.join("b.exr"), &img, &[bad]).is_err());
        assert!(!dir.join("b.exr").exists());
        let _ = fs::remove_dir_all(&dir);
    }
}

//! OpenEXR: 32-bit float RGB, and extra channels `NAME.C` for [`Layer`]s in the same
//! part, as other renderers write their output variables.

use std::io::Cursor;
use std::path::Path;

use super::{check_pixel_count, read_file, Image, Layer};
use crate::math::Rgb;
use crate::{Error, Result};

pub(super) fn encode_exr(img: &Image, name: &Path) -> Result<Vec<u8>> {
    use exr::prelude::{SpecificChannels, Vec2, WritableImage};
    let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
        let p = img.data[y * img.width + x];
        (p.x, p.y, p.z)
    });
    let image = exr::prelude::Image::from_channels((img.width, img.height), channels);
    let mut out = Cursor::new(Vec::new());
    image
        .write()
        .to_buffered(&mut out)
        .map_err(|e| Error::image(name, format!("EXR encoding failed: {e}")))?;
    Ok(out.into_inner())
}

pub(super) fn encode_exr_layers(img: &Image, layers: &[Layer], name: &Path) -> Result<Vec<u8>> {
    use exr::prelude::{
        AnyChannel, AnyChannels, Encoding, FlatSamples, LayerAttributes, SmallVec, WritableImage,
    };
    if img.width == 0 || img.height == 0 {
        return Err(Error::image(name, "cannot encode an empty image"));
    }
    let plane = |k: usize| FlatSamples::F32(img.data.iter().map(|p| p.to_array()[k]).collect());
    let mut list: SmallVec<[AnyChannel<FlatSamples>; 4]> = SmallVec::new();
    for (k, c) in ["R", "G", "B"].into_iter().enumerate() {
        list.push(AnyChannel::new(c, plane(k)));
    }
    for layer in layers {
        let k = layer.channels.len();
        if (layer.width, layer.height) != (img.width, img.height)
            || k == 0
            || layer.data.len() != k * img.data.len()
        {
            return Err(Error::image(
                name,
                format!(
                    "layer {} does not fit the {}x{} image",
                    layer.name, img.width, img.height
                ),
            ));
        }
        for (i, c) in layer.channels.iter().enumerate() {
            let values = layer.data.iter().skip(i).step_by(k).copied().collect();
            list.push(AnyChannel::new(
                format!("{}.{c}", layer.name).as_str(),
                FlatSamples::F32(values),
            ));
        }
    }
    let layer = exr::prelude::Layer::new(
        (img.width, img.height),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(list),
    );
    let mut out = Cursor::new(Vec::new());
    exr::prelude::Image::from_layer(layer)
        .write()
        .to_buffered(&mut out)
        .map_err(|e| Error::image(name, format!("EXR encoding failed: {e}")))?;
    Ok(out.into_inner())
}

/// An EXR file's channels: width, height and each channel's name with its values.
pub type ExrChannels = (usize, usize, Vec<(String, Vec<f32>)>);

/// Every channel of an EXR file's first layer by name (`R`, `albedo.R`, ...), each
/// `width * height` values from the top row: for tests and tools that read AOVs.
pub fn read_exr_channels(path: &Path) -> Result<ExrChannels> {
    use exr::prelude::{ReadChannels, ReadLayers};
    let bytes = read_file(path)?;
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| Error::image(path, format!("cannot read EXR: {e}")))?;
    let size = image.layer_data.size;
    check_pixel_count(size.0, size.1, path)?;
    let channels = image
        .layer_data
        .channel_data
        .list
        .iter()
        .map(|c| (c.name.to_string(), c.sample_data.values_as_f32().collect()))
        .collect();
    Ok((size.0, size.1, channels))
}

pub(super) fn read_exr(path: &Path) -> Result<Image> {
    use exr::prelude::{ReadChannels, ReadLayers, Vec2};
    let bytes = read_file(path)?;
    let result = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            // A header claiming more than the pixel cap gets no pixel buffer (and
            // is refused below).
            |size: Vec2<usize>, _channels| match check_pixel_count(size.0, size.1, path) {
                Ok(()) => Image::new(size.width(), size.height()),
                Err(_) => Image {
                    width: size.0,
                    height: size.1,
                    data: Vec::new(),
                },
            },
            |img: &mut Image, Vec2(x, y): Vec2<usize>, (r, g, b, _a): (f32, f32, f32, f32)| {
                let w = img.width;
                if let Some(p) = img.data.get_mut(y * w + x) {
                    *p = Rgb::new(r, g, b);
                }
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| Error::image(path, format!("cannot read EXR: {e}")))?;
    let img = result.layer_data.channel_data.pixels;
    check_pixel_count(img.width, img.height, path)?;
    Ok(img)
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{assert_bit_equal, temp_dir, test_image};
    use super::super::{read_image, write_image};
    use std::fs;

    #[test]
    fn exr_round_trip_is_exact() {
        let dir = temp_dir("exr");
        let path = dir.join("a.exr");
        let img = test_image();
        write_image(&path, &img).unwrap();
        assert_bit_equal(&read_image(&path).unwrap(), &img);
        fs::remove_dir_all(&dir).unwrap();
    }
}

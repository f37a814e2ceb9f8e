//! The page of per-technique images (`weld render --technique-images DIR`): each
//! technique's image ([`weld::transport::technique_images`]) as EXR and tone-mapped PNG,
//! and an `index.html` that lays them out by path length and light sub-path vertices.
//!
//! # Command line
//!
//! - `--technique-images DIR`: creates `DIR` if needed and writes, for every
//!   (family, s, t) that received any contribution,
//!   - `DIR/{vc|vm}-s{S}-t{T}.exr`: the weighted contributions, linear, the mean over
//!     iterations exactly like the main image (divided by the iteration count), so the
//!     weighted images of one render sum to the final image up to floating-point
//!     accumulation error;
//!   - `DIR/{vc|vm}-s{S}-t{T}.png`: the same, tone mapped with one exposure for every
//!     image of the directory (the 99th percentile of the final image's luminance maps
//!     to 1), so brightness is comparable between images;
//!   - `DIR/final.exr` and `DIR/final.png`: the final image, for reference;
//!   - `DIR/index.html`: a grid with one row per path length k and one column per s,
//!     each cell showing the technique's PNG with its label (family, technique, s, t, k
//!     and the image mean).
//!
//!   Files of an earlier run that this run did not produce are left alone (the page
//!   links only this run's files). Every file is written atomically
//!   ([`weld::fs::write_file_atomic`]).
//! - `--unweighted` (only together with `--technique-images`): also writes
//!   `DIR/{vc|vm}-s{S}-t{T}-unweighted.{exr,png}`, the contributions divided by their
//!   MIS weight, i.e. what each technique estimates on its own. Contributions whose MIS
//!   weight is exactly 0 (or not a number) cannot be unweighted and are not recorded in
//!   the unweighted images (their weighted value is 0 anyway). For the unweighted
//!   algorithms (lt, ppm) the unweighted images equal the weighted ones.

use std::fmt::Write as _;
use std::path::Path;

use rayon::prelude::*;

use weld::error::{Error, Result};
use weld::fs::write_file_atomic;
use weld::image_io::{write_image, Image};
use weld::math::luminance;
use weld::transport::technique_images::TechniqueImage;

/// The exposure the PNGs share: 1 / the 99th percentile (nearest rank) of the finite
/// luminances of `img`; 1 for an image without positive luminance.
pub fn exposure(img: &Image) -> f32 {
    let mut l: Vec<f32> = img
        .data
        .iter()
        .map(|&p| luminance(p))
        .filter(|l| l.is_finite())
        .map(|l| l.max(0.0))
        .collect();
    if l.is_empty() {
        return 1.0;
    }
    l.sort_by(f32::total_cmp);
    let rank = ((0.99 * l.len() as f64).ceil() as usize).clamp(1, l.len());
    // Finite and non-negative (NaN and infinities were dropped above).
    let mut p = l[rank - 1];
    if p <= 0.0 {
        p = l[l.len() - 1];
    }
    if p > 0.0 && (1.0 / p).is_finite() {
        1.0 / p
    } else {
        1.0
    }
}

fn scaled(img: &Image, k: f32) -> Image {
    Image {
        width: img.width,
        height: img.height,
        data: img.data.iter().map(|&p| p * k).collect(),
    }
}

fn channel_mean(img: &Image) -> f32 {
    let m = img.mean();
    (m.x + m.y + m.z) / 3.0
}

/// What the page says about the render.
#[derive(Clone, Debug)]
pub struct PageInfo {
    /// One line, e.g. `vcm cornell 16x16, 4 iterations`.
    pub description: String,
    pub max_path_length: u32,
}

/// Writes the technique images, the final image and `index.html` into `dir` (created if
/// needed); returns the number of image files written.
pub fn write_dir(
    dir: &Path,
    final_image: &Image,
    images: &[TechniqueImage],
    info: &PageInfo,
) -> Result<usize> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let k = exposure(final_image);
    let mut jobs: Vec<(String, &Image)> = vec![("final".to_string(), final_image)];
    for ti in images {
        let stem = ti.key.stem();
        if let Some(u) = &ti.unweighted {
            jobs.push((format!("{stem}-unweighted"), u));
        }
        jobs.push((stem, &ti.weighted));
    }
    // In parallel: the time goes into flushing each file to disk.
    jobs.par_iter().try_for_each(|(stem, img)| -> Result<()> {
        write_image(&dir.join(format!("{stem}.exr")), img)?;
        write_image(&dir.join(format!("{stem}.png")), &scaled(img, k))
    })?;
    let files = 2 * jobs.len();
    let html = page(final_image, images, info, k);
    write_file_atomic(&dir.join("index.html"), html.as_bytes())?;
    Ok(files)
}

fn page(final_image: &Image, images: &[TechniqueImage], info: &PageInfo, exposure: f32) -> String {
    let mut o = String::new();
    let _ = write!(
        o,
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>Weld: per-technique images</title>\n<style>\
body{{font-family:sans-serif;background:#222;color:#ddd}} table{{border-collapse:collapse}} \
td,th{{padding:4px;text-align:center;vertical-align:top;border:1px solid #444}} \
img{{width:160px;image-rendering:pixelated}} figure{{margin:2px;display:inline-block}} \
figcaption,.meta{{font-size:12px;color:#aaa}}</style></head><body>\n\
<h1>Per-technique images</h1>\n<p>{}; max path length {}. Rows: path length k; columns: \
light sub-path vertices s (t = k + 1 - s for vc, t = k + 2 - s for vm). PNGs share one \
exposure ({exposure:.4}: the final image's 99th percentile luminance maps to 1); the EXRs \
are linear. The weighted images sum to the final image.</p>\n\
<figure><img src=\"final.png\" alt=\"final\"><figcaption>final image, mean {:.6}</figcaption></figure>\n",
        super::escape(&info.description),
        info.max_path_length,
        channel_mean(final_image),
    );
    if images.is_empty() {
        o.push_str("<p>No technique received a contribution.</p></body></html>\n");
        return o;
    }
    let max_s = images.iter().map(|i| i.key.s).max().unwrap_or(0);
    let mut lengths: Vec<i64> = images.iter().map(|i| i.key.path_length()).collect();
    lengths.dedup();
    o.push_str("<table>\n<tr><th>k</th>");
    for s in 0..=max_s {
        let _ = write!(o, "<th>s = {s}</th>");
    }
    o.push_str("</tr>\n");
    for &k in &lengths {
        let row: Vec<&TechniqueImage> =
            images.iter().filter(|i| i.key.path_length() == k).collect();
        let total: f32 = row.iter().map(|i| channel_mean(&i.weighted)).sum();
        let _ = write!(
            o,
            "<tr><th>k = {k}<div class=\"meta\">sum of means {total:.6}</div></th>"
        );
        for s in 0..=max_s {
            o.push_str("<td>");
            for ti in row.iter().filter(|i| i.key.s == s) {
                let key = ti.key;
                let stem = key.stem();
                let _ = write!(
                    o,
                    "<figure><img src=\"{stem}.png\" alt=\"{stem}\"><figcaption>{} {}<br>s={} t={} k={k}<br>mean {:.6}</figcaption></figure>",
                    key.family.name(),
                    key.technique_name(),
                    key.s,
                    key.t,
                    channel_mean(&ti.weighted)
                );
                if let Some(u) = &ti.unweighted {
                    let _ = write!(
                        o,
                        "<figure><img src=\"{stem}-unweighted.png\" alt=\"{stem}-unweighted\"><figcaption>{} {} unweighted<br>s={} t={} k={k}<br>mean {:.6}</figcaption></figure>",
                        key.family.name(),
                        key.technique_name(),
                        key.s,
                        key.t,
                        channel_mean(u)
                    );
                }
            }
            o.push_str("</td>");
        }
        o.push_str("</tr>\n");
    }
    o.push_str("</table></body></html>\n");
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use weld::math::Rgb;
    use weld::transport::observer::{Contribution, Observer, Technique};
    use weld::transport::technique_images::TechniqueImages;

    fn contribution(
        technique: Technique,
        s: u32,
        t: u32,
        pixel: u32,
        weight: f32,
        v: f32,
    ) -> Contribution<'static> {
        Contribution {
            technique,
            s,
            t,
            pixel,
            weight,
            value: Rgb::new(v, 2.0 * v, 3.0 * v),
            light_path: &[],
            camera_path: &[],
        }
    }

    #[test]
    fn exposure_maps_the_99th_percentile_to_one() {
        let mut img = Image::new(100, 1);
        for (i, p) in img.data.iter_mut().enumerate() {
            *p = Rgb::splat(i as f32 + 1.0);
        }
        // Nearest rank 99 of 1..=100 is 99.
        assert!((exposure(&img) - 1.0 / 99.0).abs() < 1e-6);
        assert_eq!(exposure(&Image::new(3, 3)), 1.0);
        img.data[0] = Rgb::splat(f32::NAN);
        assert!(exposure(&img).is_finite());
    }

    #[test]
    fn writes_every_file_and_the_page() {
        let dir =
            std::env::temp_dir().join(format!("weld-technique-images-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let obs = TechniqueImages::new(2, 2, true);
        obs.contribution(&contribution(Technique::EmitterHit, 0, 2, 0, 0.5, 1.0));
        obs.contribution(&contribution(Technique::Merge, 2, 2, 3, 0.5, 1.0));
        let images = obs.images(1);
        let mut fin = Image::new(2, 2);
        fin.data[0] = Rgb::new(1.0, 2.0, 3.0);
        fin.data[3] = Rgb::new(1.0, 2.0, 3.0);
        let info = PageInfo {
            description: "test <scene>".into(),
            max_path_length: 10,
        };
        let n = write_dir(&dir.join("sub"), &fin, &images, &info).unwrap();
        assert_eq!(n, 10);
        let d = dir.join("sub");
        for f in [
            "final.exr",
            "final.png",
            "vc-s0-t2.exr",
            "vc-s0-t2.png",
            "vc-s0-t2-unweighted.exr",
            "vm-s2-t2-unweighted.png",
            "index.html",
        ] {
            assert!(d.join(f).is_file(), "{f} missing");
        }
        let html = std::fs::read_to_string(d.join("index.html")).unwrap();
        assert!(html.contains("test &lt;scene&gt;"));
        assert!(html.contains("src=\"vm-s2-t2.png\""));
        assert!(html.contains("vc emitter-hit"));
        let back = weld::image_io::read_image(&d.join("vc-s0-t2.exr")).unwrap();
        assert_eq!(back.data[0], Rgb::new(1.0, 2.0, 3.0));
        let _ = std::fs::remove_dir_all(&dir);
    }
}

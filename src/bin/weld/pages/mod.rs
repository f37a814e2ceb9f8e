//! The HTML pages the command line writes, with the images and plots they show: the
//! per-technique images of `weld render --technique-images` ([`technique_images`]), the
//! presets-by-algorithms table of `weld report` ([`report`]) and the equal-time
//! comparison of `weld compare` ([`compare`]).
//!
//! Pages take what they show as plain data and compute nothing about the render; every
//! file they write goes through [`weld::fs::write_file_atomic`] (images through
//! [`weld::image_io::write_image`], which uses it), so no reader sees half a page.

pub mod compare;
pub mod plot;
pub mod report;
pub mod technique_images;

/// `s` with HTML's special characters escaped.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A script that records on the page whether every image loaded and any script error
/// (`data-images`, `data-errors` on the body), for checks in a headless browser.
pub const LOAD_CHECK_SCRIPT: &str = "<script>\nvar weldErrors=[];window.addEventListener('error',function(e){weldErrors.push(String(e.message||e));});\nwindow.addEventListener('load',function(){var bad=[];document.querySelectorAll('img').forEach(function(i){if(!(i.complete&&i.naturalWidth>0)){bad.push(i.getAttribute('src'));}});document.body.setAttribute('data-images',bad.length?'missing '+bad.join(' '):'all loaded');document.body.setAttribute('data-errors',weldErrors.length?weldErrors.join('; '):'none');});\n</script>\n";

#[cfg(test)]
mod tests {
    #[test]
    fn escape_covers_the_special_characters() {
        assert_eq!(
            super::escape("a <b> & \"c\""),
            "a &lt;b&gt; &amp; &quot;c&quot;"
        );
    }
}

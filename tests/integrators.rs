//! What a scene's `<integrator>` changes: wrapped integrators (`moment`, `aov`) render
//! their nested integrator's image with its parameters, `direct` is paths of two
//! segments, `hide_emitters` drops the directly visible emitters; and parameters nobody
//! reads are errors in strict mode.

mod support;

use std::path::Path;

use support::{ok, refused, run, TempDir};
use weld::image_io::{read_image, Image};

/// A small scene: a diffuse sphere on a floor, a rectangle light and a constant
/// environment (so that the background is an emitter seen directly), rendered with
/// `integrator`.
fn scene(integrator: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
    {integrator}
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, -4, 1" target="0, 0, 0.5" up="0, 0, 1"/></transform>
        <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
        <film type="hdrfilm"><integer name="width" value="24"/><integer name="height" value="16"/><rfilter type="box"/></film>
    </sensor>
    <emitter type="constant"><rgb name="radiance" value="0.3, 0.4, 0.5"/></emitter>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.5, 0.4"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0" y="0" z="0.6"/><float name="radius" value="0.6"/>
        <bsdf type="diffuse"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="0.5"/><rotate x="1" angle="180"/><translate z="2.5"/></transform>
        <emitter type="area"><rgb name="radiance" value="8, 8, 8"/></emitter>
    </shape>
</scene>"#
    )
}

fn path_depth(d: u32) -> String {
    format!(r#"<integrator type="path"><integer name="max_depth" value="{d}"/></integrator>"#)
}

/// Renders `integrator`'s scene with `algorithm` and `extra` options; the image's bytes
/// and the image.
fn render(
    dir: &Path,
    tag: &str,
    integrator: &str,
    algorithm: &str,
    extra: &[&str],
) -> (Vec<u8>, Image) {
    let file = dir.join(format!("{tag}.xml"));
    std::fs::write(&file, scene(integrator)).unwrap();
    let out = dir.join(format!("{tag}-{algorithm}.pfm"));
    let mut args = vec![
        "render",
        file.to_str().unwrap(),
        "-a",
        algorithm,
        "-o",
        out.to_str().unwrap(),
        "--seed",
        "7",
    ];
    args.extend_from_slice(extra);
    ok(dir, &args);
    (std::fs::read(&out).unwrap(), read_image(&out).unwrap())
}

#[test]
fn wrapped_integrators_render_their_nested_integrators_image() {
    let dir = TempDir::new("integrators-wrapped");
    for algorithm in ["pt", "bpt", "vcm"] {
        let (path2, _) = render(dir.path(), "path2", &path_depth(2), algorithm, &[]);
        let (path3, _) = render(dir.path(), "path3", &path_depth(3), algorithm, &[]);
        assert_ne!(path2, path3, "{algorithm}: the depth must change the image");
        let moment = format!(
            r#"<integrator type="moment">{}</integrator>"#,
            path_depth(2)
        );
        let (m, _) = render(dir.path(), "moment", &moment, algorithm, &[]);
        assert!(
            m == path2,
            "{algorithm}: moment(path, max_depth 2) differs from path with max_depth 2"
        );
        let aov = format!(
            r#"<integrator type="aov"><string name="aovs" value="dd.y:depth"/>{}</integrator>"#,
            path_depth(2).replace("type=\"path\"", "type=\"path\" name=\"image\"")
        );
        let (a, _) = render(dir.path(), "aov", &aov, algorithm, &[]);
        assert!(
            a == path2,
            "{algorithm}: aov(path, max_depth 2) differs from path with max_depth 2"
        );
        let (d, _) = render(
            dir.path(),
            "direct",
            r#"<integrator type="direct"/>"#,
            algorithm,
            &[],
        );
        assert!(
            d == path2,
            "{algorithm}: direct differs from path with max_depth 2"
        );
    }
}

#[test]
fn hide_emitters_drops_the_directly_visible_emitters() {
    let dir = TempDir::new("integrators-hide");
    let hidden = r#"<integrator type="path"><boolean name="hide_emitters" value="true"/><integer name="max_depth" value="4"/></integrator>"#;
    for algorithm in ["pt", "bpt", "vcm"] {
        let (h, hi) = render(dir.path(), "hide", hidden, algorithm, &[]);
        let (m, _) = render(
            dir.path(),
            "min2",
            &path_depth(4),
            algorithm,
            &["--min-path-length", "2"],
        );
        assert!(
            h == m,
            "{algorithm}: hide_emitters differs from --min-path-length 2"
        );
        let (_, shown) = render(dir.path(), "shown", &path_depth(4), algorithm, &[]);
        // The top corner sees only the environment: black when hidden, its radiance when
        // shown.
        assert_eq!(hi.get(0, 0).max_element(), 0.0, "{algorithm}");
        assert!(
            (shown.get(0, 0).z - 0.5).abs() < 1e-4,
            "{algorithm}: {:?}",
            shown.get(0, 0)
        );
    }
    // The options still win over the file.
    let (_, one) = render(
        dir.path(),
        "hide-opt",
        hidden,
        "pt",
        &["--min-path-length", "1"],
    );
    assert!(one.get(0, 0).z > 0.4);
}

#[test]
fn integrators_that_render_no_light_are_refused_in_strict_mode() {
    let dir = TempDir::new("integrators-refused");
    for integrator in [
        r#"<integrator type="depth"/>"#,
        r#"<integrator type="aov"><string name="aovs" value="dd.y:depth"/></integrator>"#,
        r#"<integrator type="path"><integer name="max_depth" value="1"/><boolean name="hide_emitters" value="true"/></integrator>"#,
    ] {
        let file = dir.write("refused.xml", scene(integrator));
        let line = refused(
            dir.path(),
            &["render", file.to_str().unwrap(), "-o", "x.pfm"],
        );
        assert!(line.contains("refused.xml:2:"), "{line}");
        let lenient = run(
            dir.path(),
            &["render", file.to_str().unwrap(), "-o", "x.pfm", "--lenient"],
        );
        if integrator.contains("hide_emitters") {
            assert_eq!(lenient.code, Some(2), "{}", lenient.describe());
        } else {
            assert!(lenient.success(), "{}", lenient.describe());
        }
    }
}

#[test]
fn parameters_nobody_reads_are_errors_in_strict_mode_and_warnings_when_lenient() {
    let dir = TempDir::new("integrators-unread");
    let text = scene(&path_depth(3)).replace(
        r#"<bsdf type="diffuse"/>"#,
        r#"<bsdf type="diffuse"><float name="no_such_parameter" value="2"/></bsdf>"#,
    );
    let file = dir.write("unread.xml", &text);
    let line = refused(
        dir.path(),
        &["render", file.to_str().unwrap(), "-o", "x.pfm"],
    );
    let at = text
        .lines()
        .position(|l| l.contains("no_such_parameter"))
        .unwrap()
        + 1;
    assert!(line.contains(&format!("unread.xml:{at}:")), "{line}");
    assert!(line.contains("'no_such_parameter'"), "{line}");
    assert!(line.contains("--lenient"), "{line}");
    assert!(!dir.path().join("x.pfm").exists());
    let lenient = ok(
        dir.path(),
        &["render", file.to_str().unwrap(), "-o", "x.pfm", "--lenient"],
    );
    assert!(
        lenient
            .stderr
            .contains("unused parameter 'no_such_parameter'"),
        "{}",
        lenient.describe()
    );
    // An object a plugin does not read is refused the same way.
    let text = scene(&path_depth(3)).replace(
        r#"<bsdf type="diffuse"/>"#,
        r#"<bsdf type="diffuse"><texture type="checkerboard" name="no_such_texture"/></bsdf>"#,
    );
    let file = dir.write("unread-object.xml", &text);
    let line = refused(
        dir.path(),
        &["render", file.to_str().unwrap(), "-o", "x.pfm"],
    );
    assert!(
        line.contains("no_such_texture") || line.contains("checkerboard"),
        "{line}"
    );
    // The sampler's seed and the integrator's estimator parameters change only the noise.
    let text = scene(
        r#"<integrator type="path"><integer name="rr_depth" value="3"/><integer name="samples_per_pass" value="2"/></integrator>"#,
    )
    .replace(
        r#"<integer name="sample_count" value="4"/>"#,
        r#"<integer name="sample_count" value="4"/><integer name="seed" value="3"/>"#,
    );
    let file = dir.write("noise-only.xml", &text);
    ok(
        dir.path(),
        &["render", file.to_str().unwrap(), "-o", "y.pfm"],
    );
}

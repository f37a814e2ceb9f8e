//! `weld compare`: the page refers only to files that exist, its plot is SVG with a curve
//! for every algorithm, the reference is named (or the fallback said), and the page loads
//! in a real headless browser (Debian's `chromium`; skipped, saying so, where it is
//! absent).

mod support;

use std::path::Path;
use std::process::Command;

use support::{ok, refused, TempDir};

/// The values of every `src="..."` and `href="..."` in `html`.
fn references(html: &str) -> Vec<String> {
    let mut out = Vec::new();
    for attr in ["src=\"", "href=\""] {
        let mut rest = html;
        while let Some(i) = rest.find(attr) {
            rest = &rest[i + attr.len()..];
            let end = rest.find('"').unwrap();
            out.push(rest[..end].to_string());
        }
    }
    out
}

fn check_page(dir: &Path, algorithms: &[&str]) -> String {
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    let refs = references(&html);
    assert!(refs.contains(&"relmse.svg".to_string()), "{refs:?}");
    for a in algorithms {
        assert!(refs.contains(&format!("{a}.png")), "{a}");
        assert!(refs.contains(&format!("{a}-error.png")), "{a}");
    }
    for r in &refs {
        assert!(
            dir.join(r).is_file(),
            "the page refers to a missing file {r}"
        );
    }
    let svg = std::fs::read_to_string(dir.join("relmse.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).expect("the plot is well-formed XML");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    let texts: Vec<String> = doc
        .descendants()
        .filter(|n| n.is_text())
        .map(|n| n.text().unwrap_or("").trim().to_string())
        .collect();
    for a in algorithms {
        assert!(texts.iter().any(|t| t == a), "legend lacks {a}: {texts:?}");
    }
    assert!(texts.iter().any(|t| t == "relMSE") && texts.iter().any(|t| t == "time (s)"));
    let markers = doc
        .descendants()
        .filter(|n| n.has_tag_name("circle"))
        .count();
    assert!(markers >= algorithms.len(), "{markers} points");
    html
}

#[test]
fn the_page_refers_to_existing_files_and_its_plot_parses() {
    let dir = TempDir::new("page");
    let args = [
        "compare", "cornell", "-a", "pt,vcm", "-t", "0.4", "-r", "40x30", "-o", "out",
    ];
    let err = ok(&dir, &args).stderr;
    assert!(
        err.contains("most converged"),
        "the fallback is said on stderr: {err}"
    );
    let html = check_page(&dir.join("out"), &["pt", "vcm"]);
    assert!(html.contains("most converged"), "and on the page");
    // With a reference file: it is named, and the fallback is not.
    ok(
        &dir,
        &[
            "cornell", "-a", "pt", "-r", "40x30", "-i", "8", "-o", "ref.pfm",
        ],
    );
    let args = [
        "compare",
        "cornell",
        "-a",
        "pt,bpt",
        "-t",
        "0.3",
        "-r",
        "40x30",
        "--reference",
        "ref.pfm",
        "-o",
        "with-ref",
    ];
    ok(&dir, &args);
    let html = check_page(&dir.join("with-ref"), &["pt", "bpt"]);
    assert!(html.contains("Reference: ref.pfm") && !html.contains("most converged"));
    // A reference of another size: one line, status 2.
    let args = [
        "compare",
        "cornell",
        "-a",
        "pt",
        "-t",
        "0.1",
        "-r",
        "20x10",
        "--reference",
        "ref.pfm",
        "-o",
        "bad",
    ];
    let err = refused(&dir, &args);
    assert!(err.contains("ref.pfm") && err.contains("40x30"), "{err}");
}

/// The browser: `chromium` (or `chromium-browser`) on the PATH.
fn browser() -> Option<&'static str> {
    ["chromium", "chromium-browser"].into_iter().find(|b| {
        Command::new(b)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

/// The page in headless Chromium: every image and the plot load (the page's own script
/// records `naturalWidth` of each `img` on the body) and no script error occurs.
#[test]
fn the_page_loads_in_a_headless_browser() {
    let Some(browser) = browser() else {
        println!("skipped: no chromium on the PATH (apt-get install chromium)");
        return;
    };
    let dir = TempDir::new("browser");
    let args = [
        "compare", "cornell", "-a", "pt,vcm", "-t", "0.3", "-r", "32x24", "-o", "out",
    ];
    ok(&dir, &args);
    let page = dir.join("out").join("index.html");
    let profile = dir.join("profile");
    let out = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--allow-file-access-from-files",
            "--virtual-time-budget=5000",
            &format!("--user-data-dir={}", profile.display()),
            "--dump-dom",
        ])
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{browser}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dom.contains("data-images=\"all loaded\""), "images: {dom}");
    assert!(dom.contains("data-errors=\"none\""), "script errors: {dom}");
}

//! Load time of generated Mitsuba scene files against their size: 25,000, 50,000 and
//! 100,000 shapes, each with a `<translate>`, a `<ref>` to a BSDF of its own and a `$name`
//! parameter with its `<default>`. Prints seconds per file and microseconds per shape;
//! linear loading keeps the last column flat (quadratic loading would make it grow with
//! the size).
//!
//! `cargo bench --bench scene_load` (release build, no test harness; the argument
//! `--quick` stops after 25,000 shapes).

use std::path::Path;
use std::time::Instant;

use weld::scene::mitsuba::{load_str, FileOptions};

/// A scene of `n` shapes, each with its own BSDF and parameter.
fn scene(n: usize) -> String {
    let mut s = String::from(
        "<scene version=\"3.0.0\">\n<sensor type=\"perspective\"><film type=\"hdrfilm\">\
         <integer name=\"width\" value=\"8\"/><integer name=\"height\" value=\"8\"/></film></sensor>\n\
         <emitter type=\"constant\"/>\n",
    );
    for i in 0..n {
        s.push_str(&format!(
            "<default name=\"x{i}\" value=\"{i}\"/>\n<bsdf type=\"diffuse\" id=\"b{i}\"/>\n"
        ));
    }
    for i in 0..n {
        s.push_str(&format!(
            "<shape type=\"sphere\"><ref id=\"b{i}\"/><float name=\"radius\" value=\"0.25\"/>\
             <transform name=\"to_world\"><translate x=\"$x{i}\" y=\"1\"/></transform></shape>\n"
        ));
    }
    s.push_str("</scene>\n");
    s
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let opts = FileOptions {
        quiet: true,
        ..FileOptions::default()
    };
    println!(
        "{:>8} {:>10} {:>10} {:>12}",
        "shapes", "MiB", "seconds", "us/shape"
    );
    for n in [25_000, 50_000, 100_000] {
        let text = scene(n);
        let t = Instant::now();
        let loaded = match load_str(&text, Path::new("generated.xml"), &opts) {
            Ok(l) => l,
            Err(e) => {
                eprintln!("scene_load: {e}");
                std::process::exit(1);
            }
        };
        let s = t.elapsed().as_secs_f64();
        assert_eq!(loaded.primitives.len(), n);
        println!(
            "{n:>8} {:>10.1} {s:>10.3} {:>12.2}",
            text.len() as f64 / (1 << 20) as f64,
            s * 1e6 / n as f64
        );
        if quick {
            break;
        }
    }
}

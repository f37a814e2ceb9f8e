//! The file-level import graph of each crate of the repository has no circles.
//!
//! Three crates, each read from its root: the library (`src/lib.rs`), the command line
//! (`src/bin/weld/main.rs`) and the Python extension (`python/src/lib.rs`). A crate's
//! modules are found from its root's `mod` declarations (`#[path]` included); every file
//! is a node, and an edge A -> B says that code in A names an item that B defines:
//!
//! - `use crate::...`, `use super::...`, `use self::...` and uses that start at a child
//!   module or at a module brought in by another `use`;
//! - inline paths in code that start the same way (`crate::a::b::Item`,
//!   `super::x::f(...)`, `child::f(...)`, `alias::Item`).
//!
//! A path is resolved to the file that defines the item it names, not to the module it
//! passes through: a module's `use` (re-exports, `pub use`, and the names a child sees
//! in its parent) is followed to where the name is defined, so `use super::Thing`
//! where the parent only re-exports `Thing` from a sibling is an edge to the sibling. A
//! path that ends at a module (`use super::mis;`) is no edge by itself; the paths that
//! go on through it (`mis::weight(...)`) are.
//!
//! Parents and children. A module's file declares its submodules and is built from
//! them: its edges to its own descendants are left out (its re-exports, and the dispatch
//! of a closed set into one file per member, as `light/mod.rs` into `light/area.rs`).
//! A descendant's edge to an ancestor counts like any other, resolved to the file that
//! defines the item: `super::Thing` defined in the parent is an edge to the parent,
//! `super::Thing` that the parent only re-exports from a sibling is an edge to the
//! sibling. So a parent and its child never make a circle alone: they are in one when
//! the loop leaves the parent's subtree, a real mutual dependency on items across the
//! boundary of a module (two siblings that use each other's items, or a subtree that
//! uses an outside module that uses it back).
//!
//! Test code is left out: modules under `#[cfg(test)]` (inline `mod tests { .. }` and
//! test-only files), and `#[cfg(test)]` uses. Tests may use any layer.
//!
//! A failure prints each circle as its strongly connected set of files, and one
//! shortest loop through it with the `file:line` of each import that makes an edge.

#[path = "../support/mod.rs"]
mod support;

mod graph;
mod tokens;

use std::path::{Path, PathBuf};

use graph::Graph;

fn repository() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Fails with the circles of the crate whose root is `root` (relative to the repository).
fn assert_no_circles(root: &str) {
    let graph = Graph::load(&repository(), Path::new(root)).unwrap_or_else(|e| panic!("{e}"));
    let circles = graph.circles();
    assert!(
        circles.is_empty(),
        "import circles in the crate of {root}:\n{}",
        graph.describe(&circles)
    );
}

#[test]
fn library_has_no_import_circles() {
    assert_no_circles("src/lib.rs");
}

#[test]
fn command_line_has_no_import_circles() {
    assert_no_circles("src/bin/weld/main.rs");
}

#[test]
fn python_extension_has_no_import_circles() {
    assert_no_circles("python/src/lib.rs");
}

/// The circles of a synthetic crate (as sorted lists of file names).
fn circles_of(files: &[(&str, &str)]) -> Vec<Vec<String>> {
    let name = files
        .iter()
        .map(|(p, _)| p.len())
        .sum::<usize>()
        .to_string();
    let dir = support::TempDir::new(&format!("{name}-{}", files.len()));
    for (path, text) in files {
        dir.write(path, text);
    }
    let graph = Graph::load(dir.path(), Path::new("lib.rs")).unwrap();
    graph
        .circles()
        .iter()
        .map(|c| c.iter().map(|&f| graph.files[f].path.clone()).collect())
        .collect()
}

#[test]
fn finds_a_circle_through_uses_and_inline_paths() {
    let circles = circles_of(&[
        ("lib.rs", "pub mod a;\npub mod b;\npub mod c;\n"),
        ("a.rs", "use crate::b::B;\npub struct A;\n"),
        // An inline path, through a re-export of the parent.
        (
            "b.rs",
            "pub struct B;\nfn f() { let _ = crate::c::make(); }\n",
        ),
        ("c/mod.rs", "mod inner;\npub use inner::make;\n"),
        ("c/inner.rs", "use crate::a::A;\npub fn make() -> A { A }\n"),
    ]);
    assert_eq!(
        circles,
        vec![vec![
            "a.rs".to_string(),
            "b.rs".to_string(),
            "c/inner.rs".to_string()
        ]]
    );
}

#[test]
fn a_parent_and_its_children_are_one_module() {
    // The parent re-exports its children and defines what they share: no circle.
    let facade = circles_of(&[
        ("lib.rs", "pub mod p;\n"),
        (
            "p/mod.rs",
            "mod x;\nmod y;\nmod z;\npub use x::X;\npub use y::Y;\npub struct Shared;\n",
        ),
        (
            "p/x.rs",
            "use super::{Shared, Y};\npub struct X(Shared, Y);\n",
        ),
        ("p/y.rs", "pub struct Y;\n"),
        // Test code is left out.
        (
            "p/z.rs",
            "#[cfg(test)]\nmod tests { use super::super::X; }\n",
        ),
    ]);
    assert!(facade.is_empty(), "{facade:?}");
    // The parent's code uses the child's item and the child the parent's: one module.
    let inside = circles_of(&[
        ("lib.rs", "pub mod p;\n"),
        (
            "p/mod.rs",
            "mod x;\npub use x::X;\npub struct Shared;\npub fn f(x: X) {}\n",
        ),
        ("p/x.rs", "pub struct X(super::Shared);\n"),
    ]);
    assert!(inside.is_empty(), "{inside:?}");
    // A child that uses its parent, whose item uses an outside module that uses the child.
    let across = circles_of(&[
        ("lib.rs", "pub mod p;\npub mod q;\n"),
        (
            "p/mod.rs",
            "mod x;\npub use x::X;\npub struct Shared(crate::q::Q);\n",
        ),
        ("p/x.rs", "pub struct X(super::Shared);\n"),
        ("q.rs", "pub struct Q;\nfn f(_: crate::p::X) {}\n"),
    ]);
    assert_eq!(
        across,
        vec![vec![
            "p/mod.rs".to_string(),
            "p/x.rs".to_string(),
            "q.rs".to_string()
        ]]
    );
}

#[test]
fn the_tokenizer_skips_comments_strings_and_lifetimes() {
    let circles = circles_of(&[
        ("lib.rs", "pub mod a;\npub mod b;\n"),
        (
            "a.rs",
            "// use crate::b::B;\n/* crate::b::B /* nested */ crate::b::B */\n\
             fn f<'a>(s: &'a str) -> char { let _ = \"crate::b::B\"; let _ = r#\"crate::b::B\"#; '\\'' }\n\
             pub struct A;\n",
        ),
        ("b.rs", "use crate::a::A;\npub struct B;\n"),
    ]);
    assert!(circles.is_empty(), "{circles:?}");
}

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

use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet, VecDeque};
use std::path::{Path, PathBuf};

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

/// A temporary directory removed on drop.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Scratch {
        let dir =
            std::env::temp_dir().join(format!("weld-import-graph-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }

    fn write(&self, path: &str, text: &str) {
        let p = self.0.join(path);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The circles of a synthetic crate (as sorted lists of file names).
fn circles_of(files: &[(&str, &str)]) -> Vec<Vec<String>> {
    let name = files
        .iter()
        .map(|(p, _)| p.len())
        .sum::<usize>()
        .to_string();
    let dir = Scratch::new(&format!("{name}-{}", files.len()));
    for (path, text) in files {
        dir.write(path, text);
    }
    let graph = Graph::load(&dir.0, Path::new("lib.rs")).unwrap();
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

// ------------------------------------------------------------------------------- tokens

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Ident(String),
    Str(String),
    /// `::`
    Path,
    Punct(char),
}

/// The tokens of a Rust source with their line numbers; comments are dropped, literals
/// kept whole (strings as [`Tok::Str`], characters and numbers as punctuation `'0'`).
fn tokenize(src: &str) -> Vec<(Tok, usize)> {
    let c: Vec<char> = src.chars().collect();
    let mut out = Vec::new();
    let (mut i, mut line) = (0, 1);
    let is_ident = |ch: char| ch == '_' || ch.is_alphanumeric();
    while i < c.len() {
        let ch = c[i];
        let next = c.get(i + 1).copied().unwrap_or('\0');
        if ch == '\n' {
            line += 1;
            i += 1;
        } else if ch.is_whitespace() {
            i += 1;
        } else if ch == '/' && next == '/' {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if ch == '/' && next == '*' {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    if c[i] == '\n' {
                        line += 1;
                    }
                    i += 1;
                }
            }
        } else if let Some((len, hashes)) = raw_string_start(&c[i..]) {
            // r"..", r#".."#, br"..": up to the quote followed by as many hashes.
            let start_line = line;
            let mut j = i + len;
            let mut text = String::new();
            while j < c.len() {
                if c[j] == '"'
                    && c[j + 1..]
                        .iter()
                        .take(hashes)
                        .filter(|&&h| h == '#')
                        .count()
                        == hashes
                {
                    j += 1 + hashes;
                    break;
                }
                if c[j] == '\n' {
                    line += 1;
                }
                text.push(c[j]);
                j += 1;
            }
            out.push((Tok::Str(text), start_line));
            i = j;
        } else if ch == '"' || ((ch == 'b' || ch == 'c') && next == '"') {
            let start_line = line;
            let mut j = if ch == '"' { i + 1 } else { i + 2 };
            let mut text = String::new();
            while j < c.len() && c[j] != '"' {
                if c[j] == '\\' {
                    j += 1;
                }
                if c.get(j) == Some(&'\n') {
                    line += 1;
                }
                if let Some(&x) = c.get(j) {
                    text.push(x);
                }
                j += 1;
            }
            out.push((Tok::Str(text), start_line));
            i = j + 1;
        } else if ch == '\'' || (ch == 'b' && next == '\'') {
            // A character literal ('x', '\n', b'x') or a lifetime ('a, 'static).
            let j = if ch == 'b' { i + 1 } else { i };
            if c.get(j + 1) == Some(&'\\') {
                // Past the escaped character, to the closing quote.
                let mut k = j + 3;
                while k < c.len() && c[k] != '\'' {
                    k += 1;
                }
                out.push((Tok::Punct('0'), line));
                i = k + 1;
            } else if c.get(j + 2) == Some(&'\'') {
                out.push((Tok::Punct('0'), line));
                i = j + 3;
            } else {
                let mut k = j + 1;
                while k < c.len() && is_ident(c[k]) {
                    k += 1;
                }
                out.push((Tok::Punct('\''), line));
                i = k;
            }
        } else if ch.is_ascii_digit() {
            let mut j = i;
            while j < c.len()
                && (is_ident(c[j])
                    || (c[j] == '.' && c.get(j + 1).is_some_and(|d| d.is_ascii_digit())))
            {
                j += 1;
            }
            out.push((Tok::Punct('0'), line));
            i = j;
        } else if is_ident(ch) {
            let mut j = i;
            while j < c.len() && is_ident(c[j]) {
                j += 1;
            }
            let word: String = c[i..j].iter().collect();
            // Raw identifiers: r#type.
            if word == "r" && c.get(j) == Some(&'#') && c.get(j + 1).is_some_and(|&x| is_ident(x)) {
                let mut k = j + 1;
                while k < c.len() && is_ident(c[k]) {
                    k += 1;
                }
                out.push((Tok::Ident(c[j + 1..k].iter().collect()), line));
                i = k;
            } else {
                out.push((Tok::Ident(word), line));
                i = j;
            }
        } else if ch == ':' && next == ':' {
            out.push((Tok::Path, line));
            i += 2;
        } else {
            out.push((Tok::Punct(ch), line));
            i += 1;
        }
    }
    out
}

/// The length of a raw string's opening (`r#"`: 3) and its number of hashes.
fn raw_string_start(c: &[char]) -> Option<(usize, usize)> {
    let mut i = 0;
    if matches!(c.first(), Some('b') | Some('c')) {
        i += 1;
    }
    if c.get(i) != Some(&'r') {
        return None;
    }
    i += 1;
    let mut hashes = 0;
    while c.get(i) == Some(&'#') {
        hashes += 1;
        i += 1;
    }
    (c.get(i) == Some(&'"')).then_some((i + 1, hashes))
}

// -------------------------------------------------------------------------------- graph

type ModId = usize;
type FileId = usize;

struct Module {
    parent: Option<ModId>,
    file: FileId,
    children: HashMap<String, ModId>,
    /// Items defined at the module's top level.
    items: HashSet<String>,
    /// Indices into [`Graph::uses`] of the module's top-level uses.
    uses: Vec<usize>,
    test_only: bool,
}

/// One imported name of a `use` (a group gives one each).
struct Use {
    /// The module the `use` is written in.
    ctx: ModId,
    segments: Vec<String>,
    /// The name it brings in; `None` for a glob.
    name: Option<String>,
    public: bool,
    line: usize,
}

struct File {
    path: String,
    /// Identifiers in the file's code outside `use` items (of its non-test modules).
    idents: HashSet<String>,
    /// Uses written in the file (indices into [`Graph::uses`], non-test only).
    uses: Vec<usize>,
    /// Inline paths: the module they are written in, their segments, their line.
    paths: Vec<(ModId, Vec<String>, usize)>,
}

/// What a path names.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Res {
    Module(ModId),
    Item(FileId),
}

struct Graph {
    modules: Vec<Module>,
    files: Vec<File>,
    uses: Vec<Use>,
}

/// Deepest chain of re-exports followed.
const MAX_DEPTH: usize = 32;

impl Graph {
    /// Reads the crate whose root file is `root` (relative to `base`).
    fn load(base: &Path, root: &Path) -> Result<Graph, String> {
        let mut g = Graph {
            modules: Vec::new(),
            files: Vec::new(),
            uses: Vec::new(),
        };
        g.read_file(base, root, None, true, false)?;
        Ok(g)
    }

    /// Parses `path` as the module declared in `parent` (the root when `None`);
    /// `owns_dir`: whether its children sit in its own directory (`mod.rs`, `lib.rs`,
    /// `main.rs`, or a `#[path]` file).
    fn read_file(
        &mut self,
        base: &Path,
        path: &Path,
        parent: Option<ModId>,
        owns_dir: bool,
        test_only: bool,
    ) -> Result<ModId, String> {
        let full = base.join(path);
        let src = std::fs::read_to_string(&full).map_err(|e| format!("{}: {e}", full.display()))?;
        let file = self.files.len();
        self.files.push(File {
            path: normalize(path),
            idents: HashSet::new(),
            uses: Vec::new(),
            paths: Vec::new(),
        });
        let module = self.new_module(parent, file, test_only);
        // The directory of the file's children.
        let dir = if owns_dir {
            path.parent().unwrap_or(Path::new("")).to_path_buf()
        } else {
            path.with_extension("")
        };
        let toks = tokenize(&src);
        self.parse(base, &toks, file, module, &dir, path)?;
        Ok(module)
    }

    fn new_module(&mut self, parent: Option<ModId>, file: FileId, test_only: bool) -> ModId {
        self.modules.push(Module {
            parent,
            file,
            children: HashMap::new(),
            items: HashSet::new(),
            uses: Vec::new(),
            test_only,
        });
        self.modules.len() - 1
    }

    /// Walks a file's tokens: module declarations, items, uses, inline paths.
    fn parse(
        &mut self,
        base: &Path,
        toks: &[(Tok, usize)],
        file: FileId,
        root: ModId,
        dir: &Path,
        path: &Path,
    ) -> Result<(), String> {
        // Open inline modules: (module, brace depth of its body, directory of its children).
        let mut scopes: Vec<(ModId, usize, PathBuf)> = vec![(root, 0, dir.to_path_buf())];
        let mut depth = 0usize;
        let (mut public, mut cfg_test, mut path_attr) = (false, false, None::<String>);
        let mut i = 0;
        let ident = |k: usize| match toks.get(k) {
            Some((Tok::Ident(s), _)) => Some(s.as_str()),
            _ => None,
        };
        while i < toks.len() {
            let (tok, line) = (&toks[i].0, toks[i].1);
            let (module, scope_depth, scope_dir) = scopes.last().cloned().unwrap();
            let test_here = self.modules[module].test_only;
            match tok {
                Tok::Punct('#') => {
                    // An attribute: #[..] or #![..].
                    let mut k = i + 1;
                    if toks.get(k).map(|t| &t.0) == Some(&Tok::Punct('!')) {
                        k += 1;
                    }
                    if toks.get(k).map(|t| &t.0) == Some(&Tok::Punct('[')) {
                        let end = matching(toks, k, '[', ']');
                        let body = &toks[k + 1..end];
                        let words: Vec<&str> = body
                            .iter()
                            .filter_map(|t| match &t.0 {
                                Tok::Ident(s) => Some(s.as_str()),
                                _ => None,
                            })
                            .collect();
                        if words.first() == Some(&"cfg")
                            && words.contains(&"test")
                            && !words.contains(&"not")
                        {
                            cfg_test = true;
                        }
                        if words.first() == Some(&"path") {
                            if let Some((Tok::Str(s), _)) =
                                body.iter().find(|t| matches!(t.0, Tok::Str(_)))
                            {
                                path_attr = Some(s.clone());
                            }
                        }
                        i = end + 1;
                        continue;
                    }
                    i += 1;
                }
                Tok::Ident(w) if w == "pub" => {
                    public = true;
                    i += 1;
                    if toks.get(i).map(|t| &t.0) == Some(&Tok::Punct('(')) {
                        i = matching(toks, i, '(', ')') + 1;
                    }
                    continue;
                }
                Tok::Ident(w) if w == "mod" && ident(i + 1).is_some() => {
                    let name = ident(i + 1).unwrap().to_string();
                    let test = test_here || cfg_test;
                    match toks.get(i + 2).map(|t| &t.0) {
                        Some(Tok::Punct(';')) => {
                            let (child_path, owns) = match path_attr.take() {
                                Some(p) => (path.parent().unwrap_or(Path::new("")).join(p), true),
                                None => {
                                    let flat = scope_dir.join(format!("{name}.rs"));
                                    if base.join(&flat).exists() {
                                        (flat, false)
                                    } else {
                                        (scope_dir.join(&name).join("mod.rs"), true)
                                    }
                                }
                            };
                            let child =
                                self.read_file(base, &child_path, Some(module), owns, test)?;
                            self.modules[module].children.insert(name, child);
                            i += 3;
                        }
                        Some(Tok::Punct('{')) => {
                            let child = self.new_module(Some(module), file, test);
                            self.modules[module].children.insert(name.clone(), child);
                            depth += 1;
                            scopes.push((child, depth, scope_dir.join(&name)));
                            i += 3;
                        }
                        _ => i += 2,
                    }
                }
                Tok::Ident(w) if w == "use" => {
                    let end = (i..toks.len())
                        .find(|&k| toks[k].0 == Tok::Punct(';'))
                        .unwrap_or(toks.len());
                    let mut imports = Vec::new();
                    use_tree(&toks[i + 1..end], &mut Vec::new(), &mut imports);
                    if !(test_here || cfg_test) {
                        for (segments, name) in imports {
                            let u = self.uses.len();
                            self.uses.push(Use {
                                ctx: module,
                                segments,
                                name,
                                public,
                                line,
                            });
                            self.files[file].uses.push(u);
                            if depth == scope_depth {
                                self.modules[module].uses.push(u);
                            }
                        }
                    }
                    i = end + 1;
                }
                Tok::Punct('{') => {
                    depth += 1;
                    i += 1;
                }
                Tok::Punct('}') => {
                    depth = depth.saturating_sub(1);
                    if scopes.len() > 1 && depth < scope_depth {
                        scopes.pop();
                    }
                    i += 1;
                }
                Tok::Ident(w) => {
                    // An item defined at the module's top level.
                    if depth == scope_depth {
                        if let Some(name) = item_name(toks, i) {
                            self.modules[module].items.insert(name);
                        }
                    }
                    if !test_here {
                        self.files[file].idents.insert(w.clone());
                        // An inline path starts here: `a::b..`, not after `::`.
                        let after_path = i > 0 && toks[i - 1].0 == Tok::Path;
                        if !after_path && toks.get(i + 1).map(|t| &t.0) == Some(&Tok::Path) {
                            let mut segments = vec![w.clone()];
                            let mut k = i + 1;
                            while toks.get(k).map(|t| &t.0) == Some(&Tok::Path) {
                                match ident(k + 1) {
                                    Some(s) => segments.push(s.to_string()),
                                    None => break,
                                }
                                k += 2;
                            }
                            self.files[file].paths.push((module, segments, line));
                        }
                    }
                    i += 1;
                }
                _ => i += 1,
            }
            public = false;
            cfg_test = false;
        }
        Ok(())
    }

    /// What `segments`, written in module `ctx`, names; `None` for other crates and
    /// names that are not modules' (locals, prelude).
    fn resolve(&self, ctx: ModId, segments: &[String], depth: usize) -> Option<Res> {
        if depth > MAX_DEPTH || segments.is_empty() {
            return None;
        }
        let (start, rest) = match segments[0].as_str() {
            "crate" => (self.crate_root(ctx), &segments[1..]),
            "self" => (ctx, &segments[1..]),
            "super" => {
                let mut m = ctx;
                let mut k = 0;
                while segments.get(k).map(String::as_str) == Some("super") {
                    m = self.modules[m].parent?;
                    k += 1;
                }
                (m, &segments[k..])
            }
            first => match self.member(ctx, first, depth)? {
                Res::Module(m) => (m, &segments[1..]),
                item => return Some(item),
            },
        };
        self.walk(start, rest, depth)
    }

    fn crate_root(&self, mut m: ModId) -> ModId {
        while let Some(p) = self.modules[m].parent {
            m = p;
        }
        m
    }

    /// `segments` from inside module `m`: its children, items and imports.
    fn walk(&self, m: ModId, segments: &[String], depth: usize) -> Option<Res> {
        let Some(first) = segments.first() else {
            return Some(Res::Module(m));
        };
        match self.member(m, first, depth) {
            Some(Res::Module(c)) => self.walk(c, &segments[1..], depth),
            Some(item) => Some(item),
            // Not found (made by a macro, say): the module's file.
            None => Some(Res::Item(self.modules[m].file)),
        }
    }

    /// What `m::name` is: a child module, an item of `m`, or what one of `m`'s uses brings.
    fn member(&self, m: ModId, name: &str, depth: usize) -> Option<Res> {
        let module = &self.modules[m];
        if let Some(&c) = module.children.get(name) {
            return Some(Res::Module(c));
        }
        if module.items.contains(name) {
            return Some(Res::Item(module.file));
        }
        for &u in &module.uses {
            let u = &self.uses[u];
            if u.name.as_deref() == Some(name) {
                return self.resolve(u.ctx, &u.segments, depth + 1);
            }
        }
        for &u in &module.uses {
            let u = &self.uses[u];
            if u.name.is_none() {
                if let Some(Res::Module(g)) = self.resolve(u.ctx, &u.segments, depth + 1) {
                    if g != m {
                        if let Some(r) = self.member(g, name, depth + 1) {
                            return Some(r);
                        }
                    }
                }
            }
        }
        None
    }

    /// The edges of the graph: for each file, the files it imports from, each with the
    /// line of one import that makes the edge.
    fn edges(&self) -> Vec<BTreeMap<FileId, usize>> {
        let mut edges = vec![BTreeMap::new(); self.files.len()];
        for (f, file) in self.files.iter().enumerate() {
            let mut add = |to: FileId, line: usize| {
                if to != f && !self.contains(f, to) {
                    edges[f].entry(to).or_insert(line);
                }
            };
            for &u in &file.uses {
                let u = &self.uses[u];
                match &u.name {
                    None => {
                        // A glob: the items of the module that the file's code names.
                        if let Some(Res::Module(g)) = self.resolve(u.ctx, &u.segments, 0) {
                            for id in &file.idents {
                                if let Some(Res::Item(to)) = self.member(g, id, 0) {
                                    add(to, u.line);
                                }
                            }
                        }
                    }
                    // A re-export the file's code never names forwards a name: no edge.
                    Some(name) if u.public && !file.idents.contains(name) => {}
                    Some(_) => {
                        if let Some(Res::Item(to)) = self.resolve(u.ctx, &u.segments, 0) {
                            add(to, u.line);
                        }
                    }
                }
            }
            for (ctx, segments, line) in &file.paths {
                if let Some(Res::Item(to)) = self.resolve(*ctx, segments, 0) {
                    add(to, *line);
                }
            }
        }
        edges
    }

    /// Whether file `to` is one of the submodules (at any depth) of file `f`'s module.
    fn contains(&self, f: FileId, to: FileId) -> bool {
        let outer = self.file_module(f);
        let mut m = self.modules[self.file_module(to)].parent;
        while let Some(p) = m {
            if p == outer {
                return true;
            }
            m = self.modules[p].parent;
        }
        false
    }

    /// The module a file is (the outermost of the modules it holds).
    fn file_module(&self, f: FileId) -> ModId {
        (0..self.modules.len())
            .find(|&m| self.modules[m].file == f)
            .unwrap_or(0)
    }

    /// The strongly connected sets of more than one file (each sorted by path), sorted.
    fn circles(&self) -> Vec<Vec<FileId>> {
        let edges = self.edges();
        let mut sccs = tarjan(&edges);
        for c in &mut sccs {
            c.sort_by(|&a, &b| self.files[a].path.cmp(&self.files[b].path));
        }
        sccs.retain(|c| c.len() > 1);
        sccs.sort_by(|a, b| self.files[a[0]].path.cmp(&self.files[b[0]].path));
        sccs
    }

    /// Each circle's files and one shortest loop through its first file, edge by edge.
    fn describe(&self, circles: &[Vec<FileId>]) -> String {
        let edges = self.edges();
        let mut out = String::new();
        for c in circles {
            let names: Vec<&str> = c.iter().map(|&f| self.files[f].path.as_str()).collect();
            out += &format!("- a circle of {} files: {}\n", c.len(), names.join(", "));
            let inside: HashSet<FileId> = c.iter().copied().collect();
            for (from, to) in shortest_loop(&edges, c[0], &inside) {
                out += &format!(
                    "    {}:{} -> {}\n",
                    self.files[from].path, edges[from][&to], self.files[to].path
                );
            }
        }
        out
    }
}

/// The name an item keyword at `toks[i]` defines, if it is one.
fn item_name(toks: &[(Tok, usize)], i: usize) -> Option<String> {
    let word = |k: usize| match toks.get(k) {
        Some((Tok::Ident(s), _)) => Some(s.as_str()),
        _ => None,
    };
    let kw = word(i)?;
    let name = match kw {
        "fn" | "struct" | "enum" | "trait" | "type" | "union" => word(i + 1)?,
        "const" => match word(i + 1)? {
            "fn" | "unsafe" | "async" | "extern" => return None,
            n => n,
        },
        "static" => match word(i + 1)? {
            "mut" => word(i + 2)?,
            n => n,
        },
        "macro_rules" if toks.get(i + 1).map(|t| &t.0) == Some(&Tok::Punct('!')) => word(i + 2)?,
        _ => return None,
    };
    // `union` is only a keyword before a name and a brace or generics.
    if kw == "union"
        && !matches!(
            toks.get(i + 2).map(|t| &t.0),
            Some(Tok::Punct('{')) | Some(Tok::Punct('<'))
        )
    {
        return None;
    }
    Some(name.to_string())
}

/// The index of the bracket closing the one at `toks[open]`.
fn matching(toks: &[(Tok, usize)], open: usize, o: char, c: char) -> usize {
    let mut depth = 0;
    for (k, (t, _)) in toks.iter().enumerate().skip(open) {
        if *t == Tok::Punct(o) {
            depth += 1;
        } else if *t == Tok::Punct(c) {
            depth -= 1;
            if depth == 0 {
                return k;
            }
        }
    }
    toks.len().saturating_sub(1)
}

/// The imports of a use tree (the tokens between `use` and `;`): full segments, and the
/// name each brings in (`None` for a glob).
fn use_tree(
    toks: &[(Tok, usize)],
    prefix: &mut Vec<String>,
    out: &mut Vec<(Vec<String>, Option<String>)>,
) {
    let mut segments = prefix.clone();
    let mut i = 0;
    // A leading `::` names another crate.
    if toks.first().map(|t| &t.0) == Some(&Tok::Path) {
        return;
    }
    while i < toks.len() {
        match &toks[i].0 {
            Tok::Ident(s) if s == "as" => {
                if let Some((Tok::Ident(alias), _)) = toks.get(i + 1) {
                    let last = segments.last().cloned();
                    if last.as_deref() == Some("self") {
                        segments.pop();
                    }
                    if alias != "_" {
                        out.push((segments.clone(), Some(alias.clone())));
                    }
                }
                return;
            }
            Tok::Ident(s) => {
                segments.push(s.clone());
                i += 1;
            }
            Tok::Path => i += 1,
            Tok::Punct('*') => {
                out.push((segments, None));
                return;
            }
            Tok::Punct('{') => {
                let end = matching(toks, i, '{', '}');
                // Split the group at its top-level commas.
                let mut start = i + 1;
                let mut d = 0;
                for k in i + 1..=end {
                    match &toks[k].0 {
                        Tok::Punct('{') => d += 1,
                        Tok::Punct('}') if d > 0 => d -= 1,
                        Tok::Punct(',') | Tok::Punct('}') if d == 0 => {
                            if k > start {
                                use_tree(&toks[start..k], &mut segments.clone(), out);
                            }
                            start = k + 1;
                        }
                        _ => {}
                    }
                }
                return;
            }
            _ => i += 1,
        }
    }
    match segments.last().map(String::as_str) {
        Some("self") => {
            segments.pop();
            if let Some(name) = segments.last().cloned() {
                out.push((segments, Some(name)));
            }
        }
        Some(name) => {
            let name = name.to_string();
            out.push((segments, Some(name)));
        }
        None => {}
    }
}

/// A path with `/` separators and no `..` or `.` components.
fn normalize(p: &Path) -> String {
    let mut parts: Vec<String> = Vec::new();
    for c in p.components() {
        match c {
            std::path::Component::ParentDir => {
                parts.pop();
            }
            std::path::Component::Normal(s) => parts.push(s.to_string_lossy().into_owned()),
            _ => {}
        }
    }
    parts.join("/")
}

/// Tarjan's strongly connected components of a graph given as adjacency maps.
fn tarjan(edges: &[BTreeMap<FileId, usize>]) -> Vec<Vec<FileId>> {
    struct State<'a> {
        edges: &'a [BTreeMap<FileId, usize>],
        index: Vec<Option<usize>>,
        low: Vec<usize>,
        on_stack: Vec<bool>,
        stack: Vec<FileId>,
        next: usize,
        out: Vec<Vec<FileId>>,
    }
    fn visit(s: &mut State, v: FileId) {
        s.index[v] = Some(s.next);
        s.low[v] = s.next;
        s.next += 1;
        s.stack.push(v);
        s.on_stack[v] = true;
        let targets: Vec<FileId> = s.edges[v].keys().copied().collect();
        for w in targets {
            match s.index[w] {
                None => {
                    visit(s, w);
                    s.low[v] = s.low[v].min(s.low[w]);
                }
                Some(iw) if s.on_stack[w] => s.low[v] = s.low[v].min(iw),
                _ => {}
            }
        }
        if Some(s.low[v]) == s.index[v] {
            let mut c = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on_stack[w] = false;
                c.push(w);
                if w == v {
                    break;
                }
            }
            s.out.push(c);
        }
    }
    let n = edges.len();
    let mut s = State {
        edges,
        index: vec![None; n],
        low: vec![0; n],
        on_stack: vec![false; n],
        stack: Vec::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in 0..n {
        if s.index[v].is_none() {
            visit(&mut s, v);
        }
    }
    s.out
}

/// The edges of a shortest loop from `start` back to itself within `inside`.
fn shortest_loop(
    edges: &[BTreeMap<FileId, usize>],
    start: FileId,
    inside: &HashSet<FileId>,
) -> Vec<(FileId, FileId)> {
    let mut prev: HashMap<FileId, FileId> = HashMap::new();
    let mut queue = VecDeque::from([start]);
    let mut seen = BTreeSet::from([start]);
    while let Some(v) = queue.pop_front() {
        for &w in edges[v].keys() {
            if !inside.contains(&w) {
                continue;
            }
            if w == start {
                let mut path = vec![(v, w)];
                let mut x = v;
                while x != start {
                    let p = prev[&x];
                    path.push((p, x));
                    x = p;
                }
                path.reverse();
                return path;
            }
            if seen.insert(w) {
                prev.insert(w, v);
                queue.push_back(w);
            }
        }
    }
    Vec::new()
}

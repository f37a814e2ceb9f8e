//! The XML layer of Mitsuba scene files: reads a file (and the files it includes) into a
//! tree of [`Node`]s with source positions, the way Mitsuba 3's parser prepares it:
//!
//! - `$name` in attribute values is replaced by the value of parameter `name`: those given
//!   on the command line (`-D name=value`) win over `<default name=".." value=".."/>`, and of
//!   several defaults the first wins;
//! - files older than version 2.0 are upgraded: parameter names from camelCase to
//!   snake_case (`toWorld` -> `to_world`, `intIOR` -> `int_ior`), `<lookAt>` -> `<lookat>`,
//!   `diffuse_reflectance` of a diffuse BSDF -> `reflectance`;
//! - `<include filename=".."/>` is replaced by the children of the included file's `<scene>`
//!   (paths relative to the including file; cycles and deep nesting are errors);
//! - `<path value=".."/>` adds a directory where relative file names are looked up;
//! - ids of objects are collected (duplicates are errors), `<alias id=".." as=".."/>` adds
//!   another name for one.
//!
//! Attributes are checked per element (missing or unexpected ones are errors). What the
//! elements mean is up to [`super::elements`].

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use super::params::Params;
use super::positions::Positions;
use crate::error::{quote, Error, Result};

/// Largest XML file read.
pub const MAX_XML_BYTES: u64 = 64 << 20;
/// Deepest element nesting.
const MAX_DEPTH: usize = 64;
/// Deepest `<include>` nesting.
const MAX_INCLUDE_DEPTH: usize = 16;
/// Most elements over the file and all its includes.
const MAX_NODES: usize = 4_000_000;
/// Most `<include>` expansions over the file and all its includes (a file that includes
/// the next one several times, level after level, would otherwise be read and parsed
/// exponentially often before the element limit stops it).
const MAX_INCLUDES: usize = 10_000;
/// Most bytes that `$name` substitution may produce over the file and all its includes
/// (defaults may refer to earlier defaults: each doubling the last would otherwise ask
/// for 2^n bytes).
const MAX_SUBSTITUTED_BYTES: usize = 64 << 20;

/// A position in a scene file (1-based line and column).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Loc {
    pub file: Rc<Path>,
    pub line: u32,
    pub col: u32,
}

impl Loc {
    /// An error at this position.
    pub fn error(&self, message: impl Into<String>) -> Error {
        Error::Parse {
            file: self.file.to_path_buf(),
            line: self.line,
            column: self.col,
            message: message.into(),
        }
    }
}

impl std::fmt::Display for Loc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}:{}", self.file.display(), self.line, self.col)
    }
}

/// An element of a scene file after substitution, upgrade and include expansion.
#[derive(Debug)]
pub struct Node {
    pub tag: String,
    pub attrs: Vec<(String, String)>,
    pub children: Vec<Rc<Node>>,
    pub loc: Loc,
}

impl Node {
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }

    /// The element as it would be written, with its `type` or `name`: `<bsdf type="diffuse">`.
    pub fn describe(&self) -> String {
        match (self.attr("type"), self.attr("name"), self.attr("id")) {
            (Some(t), _, _) => format!("<{} type=\"{}\">", self.tag, quote(t)),
            (None, Some(n), _) => format!("<{} name=\"{}\">", self.tag, quote(n)),
            (None, None, Some(i)) => format!("<{} id=\"{}\">", self.tag, quote(i)),
            _ => format!("<{}>", self.tag),
        }
    }

    /// The directory of the file this element comes from.
    pub fn dir(&self) -> PathBuf {
        self.loc
            .file
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default()
    }

    /// An error at this element, naming it.
    pub fn error(&self, message: impl std::fmt::Display) -> Error {
        self.loc.error(format!("{}: {message}", self.describe()))
    }
}

/// Tags whose elements are objects (plugins) with a `type`.
pub const OBJECT_TAGS: &[&str] = &[
    "sensor",
    "film",
    "emitter",
    "sampler",
    "shape",
    "texture",
    "volume",
    "medium",
    "bsdf",
    "integrator",
    "phase",
    "rfilter",
    "subsurface",
];

/// Tags of named parameters.
pub const PROPERTY_TAGS: &[&str] = &[
    "integer",
    "float",
    "boolean",
    "string",
    "rgb",
    "srgb",
    "spectrum",
    "blackbody",
    "point",
    "vector",
    "transform",
];

/// Operations inside `<transform>`.
const TRANSFORM_OPS: &[&str] = &["translate", "rotate", "scale", "matrix", "lookat"];

/// A parsed scene: its root `<scene>`, the objects with ids, the search path.
#[derive(Debug)]
pub struct Document {
    pub root: Rc<Node>,
    pub ids: HashMap<String, Rc<Node>>,
    /// Directories from `<path>` elements, most recent first.
    pub search_dirs: Vec<PathBuf>,
    /// Messages about the file that do not stop loading (e.g. unused `-D` parameters).
    pub warnings: Vec<String>,
    /// Every file read for the scene, canonical where it exists ([`Document::inputs`]).
    inputs: std::cell::RefCell<Vec<PathBuf>>,
}

impl Document {
    /// Resolves a file name used by `node`: absolute, or relative to the file that contains
    /// the element, then to the `<path>` directories.
    pub fn resolve_path(&self, node: &Node, name: &str) -> PathBuf {
        let path = resolve_relative(name, &node.dir(), &self.search_dirs);
        self.inputs.borrow_mut().push(canonical(&path));
        path
    }

    /// The scene file, its includes and every file a [`Document::resolve_path`] named,
    /// canonical where they exist, in the order first used.
    pub fn inputs(&self) -> Vec<PathBuf> {
        let mut seen = std::collections::HashSet::new();
        let inputs = self.inputs.borrow();
        inputs.iter().filter(|p| seen.insert(*p)).cloned().collect()
    }
}

/// `path` with its links and `..` resolved, where it exists.
fn canonical(path: &Path) -> PathBuf {
    std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf())
}

fn resolve_relative(name: &str, dir: &Path, search: &[PathBuf]) -> PathBuf {
    let p = Path::new(name);
    if p.is_absolute() {
        return p.to_path_buf();
    }
    let first = dir.join(p);
    if first.exists() {
        return first;
    }
    for d in search {
        let c = d.join(p);
        if c.exists() {
            return c;
        }
    }
    first
}

/// Per-file state while converting.
struct FileCtx<'a, 'input> {
    /// Line and column of elements, found incrementally (elements come in document order).
    positions: &'a Positions<'input>,
    file: Rc<Path>,
    legacy: bool,
}

impl FileCtx<'_, '_> {
    fn loc(&self, node: roxmltree::Node) -> Loc {
        let (line, col) = self.positions.at(node.range().start);
        Loc {
            file: self.file.clone(),
            line,
            col,
        }
    }
}

struct Parser {
    params: Params,
    ids: HashMap<String, Rc<Node>>,
    include_stack: Vec<PathBuf>,
    search_dirs: Vec<PathBuf>,
    nodes: usize,
    /// `<include>` elements expanded so far.
    includes: usize,
    /// Bytes produced by `$name` substitution so far.
    substituted: usize,
    /// The files read: the scene file and its includes.
    inputs: Vec<PathBuf>,
}

/// Parses a scene file with command-line parameters `defines` (`-D name=value`).
pub fn parse_file(path: &Path, defines: &[(String, String)]) -> Result<Document> {
    let mut p = Parser::new(defines);
    let text = read_xml(path, None)?;
    let canonical = canonical(path);
    p.inputs.push(canonical.clone());
    p.include_stack.push(canonical);
    let root = p.root(&text, path)?;
    Ok(p.finish(root))
}

/// Parses scene text as if it came from the file `path` (relative names resolve against
/// its directory).
pub fn parse_str(text: &str, path: &Path, defines: &[(String, String)]) -> Result<Document> {
    let mut p = Parser::new(defines);
    p.include_stack.push(path.to_path_buf());
    let root = p.root(text, path)?;
    Ok(p.finish(root))
}

/// Reads an XML file into a string, with a size limit; `at` is where it was included.
fn read_xml(path: &Path, at: Option<&Loc>) -> Result<String> {
    let fail = |msg: String| match at {
        Some(loc) => loc.error(format!("<include>: {}: {msg}", quote_path(path))),
        None => Error::io(path, msg),
    };
    let bytes = crate::input::read_bounded(path, MAX_XML_BYTES).map_err(fail)?;
    String::from_utf8(bytes).map_err(|e| {
        let ok = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = 1 + ok.iter().filter(|&&b| b == b'\n').count();
        let col = 1 + ok.iter().rev().take_while(|&&b| b != b'\n').count();
        Error::Parse {
            file: path.to_path_buf(),
            line: line as u32,
            column: col as u32,
            message: "not valid UTF-8".into(),
        }
    })
}

/// Mitsuba's upgrade of parameter names: a lower-case letter followed by upper-case ones
/// becomes the letter, '_' and the upper-case run in lower case.
pub fn camel_to_snake(name: &str) -> String {
    let c: Vec<char> = name.chars().collect();
    let mut out = String::with_capacity(name.len() + 4);
    let mut i = 0;
    while i < c.len() {
        out.push(c[i]);
        if c[i].is_ascii_lowercase() && i + 1 < c.len() && c[i + 1].is_ascii_uppercase() {
            out.push('_');
            i += 1;
            while i < c.len() && c[i].is_ascii_uppercase() {
                out.push(c[i].to_ascii_lowercase());
                i += 1;
            }
            continue;
        }
        i += 1;
    }
    out
}

/// Parses "major.minor.patch" (missing parts are 0).
fn parse_version(v: &str) -> Option<(u32, u32, u32)> {
    let mut parts = v.trim().split('.');
    let mut next = |required: bool| -> Option<u32> {
        match parts.next() {
            Some(p) => p.trim().parse().ok(),
            None if required => None,
            None => Some(0),
        }
    };
    let r = (next(true)?, next(false)?, next(false)?);
    parts.next().is_none().then_some(r)
}

/// The newest major version of the scene-file format Weld reads (Mitsuba 3's): files of a
/// later major version may mean something else and are refused.
pub const NEWEST_MAJOR_VERSION: u32 = 3;

/// Refuses versions Weld cannot read: later major versions than Mitsuba 3's.
fn check_version(v: (u32, u32, u32), text: &str, loc: &Loc) -> Result<()> {
    if v.0 > NEWEST_MAJOR_VERSION {
        return Err(loc.error(format!(
            "<scene>: version '{}' is not supported (Weld reads Mitsuba scene files up to version 3.x)",
            quote(text)
        )));
    }
    Ok(())
}

/// A file path as messages show it: in full on one line when it is of a length a file
/// system accepts, else cut like any user-supplied value.
pub fn quote_path(path: &Path) -> String {
    let s = path.display().to_string();
    if s.len() > 1024 {
        return quote(&s);
    }
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

/// Attributes an element must have and may have.
fn attribute_rules(tag: &str) -> Option<(&'static [&'static str], &'static [&'static str])> {
    Some(match tag {
        "scene" => (&[], &["version", "type"]),
        t if OBJECT_TAGS.contains(&t) => (&["type"], &["id", "name"]),
        "integer" | "float" | "boolean" | "string" => (&["name", "value"], &[]),
        "rgb" | "srgb" => (&["name", "value"], &["intent"]),
        "spectrum" => (&["name"], &["value", "filename", "intent", "type"]),
        "blackbody" => (&["name"], &["temperature", "scale"]),
        "point" | "vector" => (&["name"], &["value", "x", "y", "z"]),
        "transform" => (&["name"], &[]),
        "translate" | "scale" => (&[], &["value", "x", "y", "z"]),
        "rotate" => (&["angle"], &["value", "x", "y", "z"]),
        "matrix" => (&["value"], &[]),
        "lookat" => (&["origin", "target"], &["up"]),
        "ref" => (&["id"], &["name"]),
        "include" => (&["filename"], &[]),
        "default" => (&["name", "value"], &[]),
        "alias" => (&["id", "as"], &[]),
        "path" => (&["value"], &[]),
        _ => return None,
    })
}

impl Parser {
    fn new(defines: &[(String, String)]) -> Parser {
        Parser {
            params: Params::new(defines),
            ids: HashMap::new(),
            include_stack: Vec::new(),
            search_dirs: Vec::new(),
            nodes: 0,
            includes: 0,
            substituted: 0,
            inputs: Vec::new(),
        }
    }

    fn finish(self, root: Rc<Node>) -> Document {
        let warnings = self
            .params
            .iter()
            .filter(|p| p.from_command_line && !p.used)
            .map(|p| {
                format!(
                    "{}: parameter '{}' (-D) is not used",
                    root.loc.file.display(),
                    quote(&p.name)
                )
            })
            .collect();
        Document {
            root,
            ids: self.ids,
            search_dirs: self.search_dirs,
            warnings,
            inputs: std::cell::RefCell::new(self.inputs),
        }
    }

    /// Parses the main file: its root must be `<scene version="...">`.
    fn root(&mut self, text: &str, path: &Path) -> Result<Rc<Node>> {
        let file: Rc<Path> = Rc::from(path);
        let doc = parse_xml_text(text, &file)?;
        let positions = Positions::new(text);
        let el = doc.root_element();
        let start = FileCtx {
            positions: &positions,
            file: file.clone(),
            legacy: false,
        };
        let loc = start.loc(el);
        if el.tag_name().name() != "scene" {
            return Err(loc.error(format!(
                "<{}>: the root element must be <scene>",
                quote(el.tag_name().name())
            )));
        }
        let version = el
            .attribute("version")
            .ok_or_else(|| loc.error("<scene>: missing attribute 'version'"))?;
        let version = self.substitute(version, &loc)?;
        let v = parse_version(&version).ok_or_else(|| {
            loc.error(format!(
                "<scene>: could not parse version number '{}'",
                quote(&version)
            ))
        })?;
        check_version(v, &version, &loc)?;
        let ctx = FileCtx {
            legacy: v.0 < 2,
            ..start
        };
        let attrs = self.attributes(&ctx, el, "scene", None, &loc)?;
        let mut children = Vec::new();
        for ch in el.children() {
            self.convert(&ctx, ch, 1, "scene", None, &mut children)?;
        }
        Ok(Rc::new(Node {
            tag: "scene".into(),
            attrs,
            children,
            loc,
        }))
    }

    /// Replaces `$name` by parameter values (longest name first at each `$`).
    fn substitute(&mut self, value: &str, loc: &Loc) -> Result<String> {
        if !value.contains('$') {
            return Ok(value.to_string());
        }
        let mut out = String::with_capacity(value.len());
        let mut rest = value;
        while let Some(i) = rest.find('$') {
            out.push_str(&rest[..i]);
            let after = &rest[i + 1..];
            match self.params.longest_prefix(after) {
                Some(p) => {
                    self.substituted += p.value.len();
                    if self.substituted > MAX_SUBSTITUTED_BYTES {
                        return Err(loc.error(format!(
                            "parameter substitution produces more than {MAX_SUBSTITUTED_BYTES} bytes"
                        )));
                    }
                    out.push_str(&p.value);
                    rest = &after[p.name.len()..];
                }
                None => {
                    let name: String = after
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    return Err(loc.error(format!(
                        "undefined parameter '${}' in \"{}\" (define it with <default> or -D {}=...)",
                        quote(&name),
                        quote(value),
                        quote(&name)
                    )));
                }
            }
        }
        out.push_str(rest);
        Ok(out)
    }

    /// Collects, substitutes, upgrades and checks the attributes of an element.
    fn attributes(
        &mut self,
        ctx: &FileCtx,
        el: roxmltree::Node,
        tag: &str,
        parent_type: Option<&str>,
        loc: &Loc,
    ) -> Result<Vec<(String, String)>> {
        let mut attrs: Vec<(String, String)> = Vec::new();
        for a in el.attributes() {
            let name = a.name().to_string();
            let mut value = self.substitute(a.value(), loc)?;
            if name == "name" && ctx.legacy && tag != "default" {
                value = camel_to_snake(&value);
                if parent_type == Some("diffuse") && value == "diffuse_reflectance" {
                    value = "reflectance".into();
                }
            }
            attrs.push((name, value));
        }
        let (required, optional) = attribute_rules(tag)
            .ok_or_else(|| loc.error(format!("unexpected element <{}>", quote(tag))))?;
        for (n, _) in &attrs {
            if !required.contains(&n.as_str()) && !optional.contains(&n.as_str()) {
                return Err(loc.error(format!("<{tag}>: unexpected attribute '{}'", quote(n))));
            }
        }
        for r in required {
            if !attrs.iter().any(|(n, _)| n == r) {
                return Err(loc.error(format!("<{tag}>: missing attribute '{r}'")));
            }
        }
        if let Some((_, n)) = attrs.iter().find(|(n, _)| n == "name" || n == "id") {
            if n.is_empty() {
                return Err(loc.error(format!("<{tag}>: empty name or id")));
            }
        }
        Ok(attrs)
    }

    /// Converts one XML node (and its subtree) into `out`; `parent` is the parent's tag.
    fn convert(
        &mut self,
        ctx: &FileCtx,
        el: roxmltree::Node,
        depth: usize,
        parent: &str,
        parent_type: Option<&str>,
        out: &mut Vec<Rc<Node>>,
    ) -> Result<()> {
        if el.is_text() {
            let t = el.text().unwrap_or("");
            if !t.trim().is_empty() {
                return Err(ctx
                    .loc(el)
                    .error(format!("unexpected text '{}'", quote(t.trim()))));
            }
            return Ok(());
        }
        if !el.is_element() {
            return Ok(()); // comments, processing instructions
        }
        let loc = ctx.loc(el);
        if depth > MAX_DEPTH {
            return Err(loc.error(format!(
                "elements are nested deeper than {MAX_DEPTH} levels"
            )));
        }
        self.nodes += 1;
        if self.nodes > MAX_NODES {
            return Err(loc.error(format!("more than {MAX_NODES} elements")));
        }
        let raw = el.tag_name().name();
        let tag = if ctx.legacy && raw == "lookAt" {
            "lookat"
        } else {
            raw
        };
        let attrs = self.attributes(ctx, el, tag, parent_type, &loc)?;
        let get = |n: &str| attrs.iter().find(|(k, _)| k == n).map(|(_, v)| v.clone());

        // Structure: what may contain what.
        let parent_is_transform = parent == "transform";
        let is_op = TRANSFORM_OPS.contains(&tag);
        if parent_is_transform != is_op {
            return Err(loc.error(if is_op {
                format!("<{tag}> can only occur inside <transform>")
            } else {
                format!("<{tag}> cannot occur inside <transform>")
            }));
        }
        if tag == "scene" {
            return Err(loc.error("<scene> cannot be nested"));
        }
        // a typed <spectrum> (blackbody) holds its parameters
        let typed_spectrum = parent == "spectrum" && parent_type.is_some();
        let container = parent == "scene" || OBJECT_TAGS.contains(&parent) || typed_spectrum;
        if !container && !parent_is_transform {
            return Err(loc.error(format!("<{tag}> cannot occur inside <{parent}>")));
        }

        match tag {
            "default" => {
                let name = get("name").unwrap_or_default();
                if name.contains(',') || name.contains('$') {
                    return Err(loc.error(format!(
                        "<default>: invalid parameter name '{}'",
                        quote(&name)
                    )));
                }
                self.params
                    .add_default(&name, &get("value").unwrap_or_default());
                ensure_no_children(ctx, el, tag)?;
                Ok(())
            }
            "path" => {
                ensure_no_children(ctx, el, tag)?;
                if parent != "scene" {
                    return Err(loc.error("<path> can only occur directly inside <scene>"));
                }
                let value = get("value").unwrap_or_default();
                let dir = resolve_relative(&value, &node_dir(&ctx.file), &self.search_dirs);
                if !dir.is_dir() {
                    return Err(loc.error(format!(
                        "<path>: directory '{}' not found",
                        quote_path(&dir)
                    )));
                }
                self.search_dirs.insert(0, dir);
                Ok(())
            }
            "alias" => {
                ensure_no_children(ctx, el, tag)?;
                let id = get("id").unwrap_or_default();
                let alias = get("as").unwrap_or_default();
                let target =
                    self.ids.get(&id).cloned().ok_or_else(|| {
                        loc.error(format!("<alias>: unknown id '{}'", quote(&id)))
                    })?;
                self.add_id(alias, target, &loc)
            }
            "include" => {
                ensure_no_children(ctx, el, tag)?;
                let name = get("filename").unwrap_or_default();
                self.include(&name, &loc, depth, parent, parent_type, out)
            }
            _ => {
                let is_property = PROPERTY_TAGS.contains(&tag);
                let own_type = get("type");
                let mut children = Vec::new();
                for ch in el.children() {
                    let holds = tag == "transform" || (tag == "spectrum" && own_type.is_some());
                    if is_property && !holds && ch.is_element() {
                        return Err(ctx.loc(ch).error(format!(
                            "<{}> cannot occur inside <{tag}>",
                            quote(ch.tag_name().name())
                        )));
                    }
                    if is_op && ch.is_element() {
                        return Err(ctx.loc(ch).error(format!(
                            "<{}> cannot occur inside <{tag}>",
                            quote(ch.tag_name().name())
                        )));
                    }
                    let ptype = if tag == "bsdf" || tag == "spectrum" {
                        own_type.as_deref()
                    } else {
                        None
                    };
                    self.convert(ctx, ch, depth + 1, tag, ptype, &mut children)?;
                }
                let node = Rc::new(Node {
                    tag: tag.to_string(),
                    attrs,
                    children,
                    loc: loc.clone(),
                });
                if OBJECT_TAGS.contains(&tag) {
                    if let Some(id) = node.attr("id") {
                        self.add_id(id.to_string(), node.clone(), &loc)?;
                    }
                }
                out.push(node);
                Ok(())
            }
        }
    }

    fn add_id(&mut self, id: String, node: Rc<Node>, loc: &Loc) -> Result<()> {
        if let Some(prev) = self.ids.get(&id) {
            return Err(loc.error(format!(
                "duplicate id '{}' (first defined at {})",
                quote(&id),
                prev.loc
            )));
        }
        self.ids.insert(id, node);
        Ok(())
    }

    fn include(
        &mut self,
        name: &str,
        loc: &Loc,
        depth: usize,
        parent: &str,
        parent_type: Option<&str>,
        out: &mut Vec<Rc<Node>>,
    ) -> Result<()> {
        let path = resolve_relative(name, &node_dir(&loc.file), &self.search_dirs);
        if path.is_dir() {
            return Err(loc.error(format!(
                "<include>: '{}' ({}) is a directory, not a scene file",
                quote(name),
                quote_path(&path)
            )));
        }
        // A device or FIFO is refused by the read, as not a regular file.
        if !path.exists() {
            return Err(loc.error(format!(
                "<include>: included file '{}' not found ({})",
                quote(name),
                quote_path(&path)
            )));
        }
        if self.include_stack.len() > MAX_INCLUDE_DEPTH {
            return Err(loc.error(format!(
                "<include>: includes are nested deeper than {MAX_INCLUDE_DEPTH} levels"
            )));
        }
        self.includes += 1;
        if self.includes > MAX_INCLUDES {
            return Err(loc.error(format!(
                "<include>: more than {MAX_INCLUDES} includes expanded"
            )));
        }
        let canonical = std::fs::canonicalize(&path).unwrap_or_else(|_| path.clone());
        if self.include_stack.contains(&canonical) {
            return Err(loc.error(format!(
                "<include>: '{}' includes itself (include cycle)",
                quote_path(&path)
            )));
        }
        let text = read_xml(&path, Some(loc))?;
        self.inputs.push(canonical.clone());
        let file: Rc<Path> = Rc::from(path.as_path());
        let doc = parse_xml_text(&text, &file)?;
        let positions = Positions::new(&text);
        let el = doc.root_element();
        let start = FileCtx {
            positions: &positions,
            file: file.clone(),
            legacy: false,
        };
        let root_loc = start.loc(el);
        self.include_stack.push(canonical);
        let result = (|| {
            if el.tag_name().name() == "scene" {
                let legacy = match el.attribute("version") {
                    Some(v) => {
                        let v = self.substitute(v, &root_loc)?;
                        let parsed = parse_version(&v).ok_or_else(|| {
                            root_loc.error(format!(
                                "<scene>: could not parse version number '{}'",
                                quote(&v)
                            ))
                        })?;
                        check_version(parsed, &v, &root_loc)?;
                        parsed.0 < 2
                    }
                    None => false,
                };
                let ctx = FileCtx { legacy, ..start };
                self.attributes(&ctx, el, "scene", None, &root_loc)?;
                for ch in el.children() {
                    self.convert(&ctx, ch, depth, parent, parent_type, out)?;
                }
                Ok(())
            } else {
                self.convert(&start, el, depth, parent, parent_type, out)
            }
        })();
        self.include_stack.pop();
        result
    }
}

fn node_dir(file: &Path) -> PathBuf {
    file.parent().map(Path::to_path_buf).unwrap_or_default()
}

fn ensure_no_children(ctx: &FileCtx, el: roxmltree::Node, tag: &str) -> Result<()> {
    for ch in el.children() {
        if ch.is_element() || (ch.is_text() && !ch.text().unwrap_or("").trim().is_empty()) {
            return Err(ctx.loc(ch).error(format!("<{tag}> cannot have content")));
        }
    }
    Ok(())
}

/// Parses XML text with limits; errors carry the file position.
fn parse_xml_text<'input>(
    text: &'input str,
    file: &Rc<Path>,
) -> Result<roxmltree::Document<'input>> {
    let opts = roxmltree::ParsingOptions {
        allow_dtd: false,
        nodes_limit: 8_000_000,
        ..Default::default()
    };
    roxmltree::Document::parse_with_options(text, opts).map_err(|e| {
        let pos = e.pos();
        let msg = e.to_string();
        let suffix = format!(" at {pos}");
        let msg = msg.replace(&suffix, "");
        Error::Parse {
            file: file.to_path_buf(),
            line: pos.row,
            column: pos.col,
            // The parser's message may hold text of the file (an entity name): cut when long.
            message: if msg.len() > 200 {
                format!("malformed XML: {}", quote(&msg))
            } else {
                format!("malformed XML: {msg}")
            },
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Document> {
        parse_str(text, Path::new("test.xml"), &[])
    }

    #[test]
    fn camel_case_upgrade_matches_mitsuba() {
        for (a, b) in [
            ("toWorld", "to_world"),
            ("intIOR", "int_ior"),
            ("extIOR", "ext_ior"),
            ("sampleCount", "sample_count"),
            ("maxDepth", "max_depth"),
            ("fovAxis", "fov_axis"),
            ("diffuseReflectance", "diffuse_reflectance"),
            ("nImportons", "n_importons"),
            ("radiance", "radiance"),
            ("", ""),
        ] {
            assert_eq!(camel_to_snake(a), b);
        }
    }

    #[test]
    fn positions_are_line_and_column() {
        let d =
            parse("<scene version=\"3.0.0\">\n  <integrator type=\"path\"/>\n</scene>").unwrap();
        let n = &d.root.children[0];
        assert_eq!((n.loc.line, n.loc.col), (2, 3));
        let e = parse("<scene version=\"3.0.0\">\n\n   <bogus/>\n</scene>").unwrap_err();
        assert!(e.to_string().starts_with("test.xml:3:4: "), "{e}");
        let e = parse("<scene version=\"3.0.0\">\n<shape type=\"obj\">\n</scene>").unwrap_err();
        assert!(e.to_string().starts_with("test.xml:3:"), "{e}");
        assert!(e.to_string().contains("malformed XML"), "{e}");
    }

    #[test]
    fn substitution_takes_the_longest_name() {
        let d = parse_str(
            "<scene version=\"3.0.0\"><default name=\"a\" value=\"1\"/><default name=\"ab\" value=\"2\"/>\
             <default name=\"a\" value=\"9\"/><integer name=\"x\" value=\"$ab$a\"/></scene>",
            Path::new("t.xml"),
            &[],
        )
        .unwrap();
        assert_eq!(d.root.children[0].attr("value"), Some("21"));
        let d = parse_str(
            "<scene version=\"3.0.0\"><default name=\"a\" value=\"1\"/><integer name=\"x\" value=\"$a\"/></scene>",
            Path::new("t.xml"),
            &[("a".into(), "5".into()), ("unused".into(), "0".into())],
        )
        .unwrap();
        assert_eq!(d.root.children[0].attr("value"), Some("5"));
        assert_eq!(d.warnings.len(), 1);
        assert!(
            parse("<scene version=\"3\"><integer name=\"x\" value=\"$nope\"/></scene>")
                .unwrap_err()
                .to_string()
                .contains("'$nope'")
        );
    }

    #[test]
    fn structure_and_attributes_are_checked() {
        for (text, needle) in [
            ("<scene><integer name=\"a\" value=\"1\"/></scene>", "missing attribute 'version'"),
            ("<scene version=\"x.y\"/>", "version number"),
            ("<shape version=\"3.0\"/>", "root element"),
            ("<scene version=\"3\"><float name=\"a\"/></scene>", "missing attribute 'value'"),
            ("<scene version=\"3\"><float name=\"a\" value=\"1\" bad=\"2\"/></scene>", "unexpected attribute 'bad'"),
            ("<scene version=\"3\"><translate x=\"1\"/></scene>", "only occur inside <transform>"),
            ("<scene version=\"3\"><float name=\"a\" value=\"1\"><float name=\"b\" value=\"1\"/></float></scene>", "cannot occur inside <float>"),
            ("<scene version=\"3\"><bsdf type=\"diffuse\" id=\"a\"/><bsdf type=\"diffuse\" id=\"a\"/></scene>", "duplicate id 'a'"),
            ("<scene version=\"3\"><bsdf/></scene>", "missing attribute 'type'"),
            ("<scene version=\"3\">text</scene>", "unexpected text"),
            ("<scene version=\"3\"><alias id=\"x\" as=\"y\"/></scene>", "unknown id 'x'"),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains(needle), "{text}: {e}");
            assert!(e.starts_with("test.xml:1:"), "{e}");
        }
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_stack_overflow() {
        let mut s = String::from("<scene version=\"3\">");
        for _ in 0..10_000 {
            s.push_str("<bsdf type=\"twosided\">");
        }
        for _ in 0..10_000 {
            s.push_str("</bsdf>");
        }
        s.push_str("</scene>");
        assert!(parse(&s).unwrap_err().to_string().contains("nested deeper"));
    }
}

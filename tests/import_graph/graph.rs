//! The file-level import graph of a crate: its modules, their uses resolved to the files
//! that define the items, and its circles (strongly connected sets).

#![allow(unused_imports)]
use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet, VecDeque};
use std::path::{Path, PathBuf};

use super::tokens::*;

pub(crate) type ModId = usize;
pub(crate) type FileId = usize;

pub(crate) struct Module {
    pub(crate) parent: Option<ModId>,
    pub(crate) file: FileId,
    pub(crate) children: HashMap<String, ModId>,
    /// Items defined at the module's top level.
    pub(crate) items: HashSet<String>,
    /// Indices into [`Graph::uses`] of the module's top-level uses.
    pub(crate) uses: Vec<usize>,
    pub(crate) test_only: bool,
}

/// One imported name of a `use` (a group gives one each).
pub(crate) struct Use {
    /// The module the `use` is written in.
    pub(crate) ctx: ModId,
    pub(crate) segments: Vec<String>,
    /// The name it brings in; `None` for a glob.
    pub(crate) name: Option<String>,
    pub(crate) public: bool,
    pub(crate) line: usize,
}

pub(crate) struct File {
    pub(crate) path: String,
    /// Identifiers in the file's code outside `use` items (of its non-test modules).
    pub(crate) idents: HashSet<String>,
    /// Uses written in the file (indices into [`Graph::uses`], non-test only).
    pub(crate) uses: Vec<usize>,
    /// Inline paths: the module they are written in, their segments, their line.
    pub(crate) paths: Vec<(ModId, Vec<String>, usize)>,
}

/// What a path names.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Res {
    Module(ModId),
    Item(FileId),
}

pub(crate) struct Graph {
    pub(crate) modules: Vec<Module>,
    pub(crate) files: Vec<File>,
    pub(crate) uses: Vec<Use>,
}

/// Deepest chain of re-exports followed.
pub(crate) const MAX_DEPTH: usize = 32;

impl Graph {
    /// Reads the crate whose root file is `root` (relative to `base`).
    pub(crate) fn load(base: &Path, root: &Path) -> Result<Graph, String> {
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
    pub(crate) fn read_file(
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

    pub(crate) fn new_module(
        &mut self,
        parent: Option<ModId>,
        file: FileId,
        test_only: bool,
    ) -> ModId {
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
    pub(crate) fn parse(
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
                    use_tree(&toks[i + 1..end], &[], &mut imports);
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
    pub(crate) fn resolve(&self, ctx: ModId, segments: &[String], depth: usize) -> Option<Res> {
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

    pub(crate) fn crate_root(&self, mut m: ModId) -> ModId {
        while let Some(p) = self.modules[m].parent {
            m = p;
        }
        m
    }

    /// `segments` from inside module `m`: its children, items and imports.
    pub(crate) fn walk(&self, m: ModId, segments: &[String], depth: usize) -> Option<Res> {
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
    pub(crate) fn member(&self, m: ModId, name: &str, depth: usize) -> Option<Res> {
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
    pub(crate) fn edges(&self) -> Vec<BTreeMap<FileId, usize>> {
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
    pub(crate) fn contains(&self, f: FileId, to: FileId) -> bool {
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
    pub(crate) fn file_module(&self, f: FileId) -> ModId {
        (0..self.modules.len())
            .find(|&m| self.modules[m].file == f)
            .unwrap_or(0)
    }

    /// The strongly connected sets of more than one file (each sorted by path), sorted.
    pub(crate) fn circles(&self) -> Vec<Vec<FileId>> {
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
    pub(crate) fn describe(&self, circles: &[Vec<FileId>]) -> String {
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
pub(crate) fn item_name(toks: &[(Tok, usize)], i: usize) -> Option<String> {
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
pub(crate) fn matching(toks: &[(Tok, usize)], open: usize, o: char, c: char) -> usize {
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
pub(crate) fn use_tree(
    toks: &[(Tok, usize)],
    prefix: &[String],
    out: &mut Vec<(Vec<String>, Option<String>)>,
) {
    let mut segments = prefix.to_vec();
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
                                use_tree(&toks[start..k], &segments, out);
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
pub(crate) fn normalize(p: &Path) -> String {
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
pub(crate) fn tarjan(edges: &[BTreeMap<FileId, usize>]) -> Vec<Vec<FileId>> {
    struct State<'a> {
        edges: &'a [BTreeMap<FileId, usize>],
        index: Vec<Option<usize>>,
        low: Vec<usize>,
        on_stack: Vec<bool>,
        stack: Vec<FileId>,
        next: usize,
        out: Vec<Vec<FileId>>,
    }
    pub(crate) fn visit(s: &mut State, v: FileId) {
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
pub(crate) fn shortest_loop(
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

//! The module layering of `docs/architecture.md`, checked on the source: every file of the
//! library under `src/` is parsed (with `syn`), the `crate::…`, `super::…` and `self::…` paths of
//! its non-test code are collected (use trees, expression, type and pattern paths, paths inside
//! macro calls, and path strings in attributes such as serde's `deserialize_with`), and two
//! things must hold:
//!
//! - no cycle, neither between the top-level modules nor between the sibling submodules of any
//!   module folder (`scene/build` ↔ `scene/desc`, say); a failure spells the cycle out as
//!   `a -> b -> a` with the file and line of each edge;
//! - every top-level module uses only modules of a lower layer of [`LAYERS`] (an edge going
//!   sideways or up fails, naming the layers).
//!
//! Code under `#[cfg(test)]` (and `#[test]` functions) is skipped, and so are comments and doc
//! links: a test may use anything, and a doc link is no dependency.

use proc_macro2::{Span, TokenStream, TokenTree};
use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::path::{Path, PathBuf};
use syn::punctuated::Punctuated;
use syn::visit::Visit;

/// The top-level modules of `src/`, bottom layer first: a module may use only modules of the
/// layers below its own (never its own layer, never above). The order of `docs/architecture.md`.
const LAYERS: &[&[&str]] = &[
    // Leaves: use no other module of the crate.
    &[
        "rng",
        "optics",
        "input",
        "io",
        "validate",
        "records",
        "gpu_types",
        "profile",
    ],
    &["geometry"],
    &["world"],
    &["trace"],
    &["depth"],
    &["sensor"],
    &["slosh"],
    &["scene"],
    &["gpu"],
    &["pipeline"],
    &["dataset"],
    &["estimate"],
    &["eval", "export"],
    &["schema", "bench"],
];

/// Where a path was written: file (relative to the crate root) and 1-based line.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Site {
    file: PathBuf,
    line: usize,
}

impl std::fmt::Display for Site {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.file.display(), self.line)
    }
}

/// A directed graph of modules: from → to → the sites of the paths that make the edge.
type Graph = BTreeMap<String, BTreeMap<String, Vec<Site>>>;

/// One `crate::…` reference: the file module it is written in, the absolute path it names (from
/// the crate root, re-exports not yet followed) and where.
#[derive(Clone, Debug)]
struct Reference {
    from: Vec<String>,
    to: Vec<String>,
    site: Site,
}

/// What the parser finds in a source tree.
#[derive(Debug, Default)]
struct Crate {
    /// Every module backed by a file (`[]` is the crate root), and whether it is a folder.
    modules: BTreeSet<Vec<String>>,
    /// Names re-exported by a module (`pub use build::Scene` in `scene`): module → name →
    /// absolute path.
    reexports: BTreeMap<Vec<String>, BTreeMap<String, Vec<String>>>,
    /// Every reference of non-test code.
    references: Vec<Reference>,
}

/// Whether a `#[cfg(…)]` predicate holds in a non-test build: `Some(false)` only where it surely
/// does not (`test`, `all(test, …)`, `not(not(test))`); unknown predicates (`feature = "x"`) give
/// `None`, code that some build compiles.
fn cfg_holds(meta: &syn::Meta) -> Option<bool> {
    match meta {
        syn::Meta::Path(p) if p.is_ident("test") => Some(false),
        syn::Meta::List(list) => {
            let nested = list
                .parse_args_with(Punctuated::<syn::Meta, syn::Token![,]>::parse_terminated)
                .ok()?;
            let values: Vec<Option<bool>> = nested.iter().map(cfg_holds).collect();
            if list.path.is_ident("not") {
                values.first().copied().flatten().map(|v| !v)
            } else if list.path.is_ident("all") {
                if values.contains(&Some(false)) {
                    Some(false)
                } else if values.iter().all(|v| *v == Some(true)) {
                    Some(true)
                } else {
                    None
                }
            } else if list.path.is_ident("any") {
                if values.contains(&Some(true)) {
                    Some(true)
                } else if values.iter().all(|v| *v == Some(false)) {
                    Some(false)
                } else {
                    None
                }
            } else {
                None
            }
        }
        _ => None,
    }
}

/// Whether attributes `attrs` make their item test-only (`#[cfg(test)]`, `#[test]`).
fn test_only(attrs: &[syn::Attribute]) -> bool {
    attrs.iter().any(|a| {
        if a.path().is_ident("test") {
            return true;
        }
        if !a.path().is_ident("cfg") {
            return false;
        }
        a.parse_args::<syn::Meta>()
            .map(|m| cfg_holds(&m) == Some(false))
            .unwrap_or(false)
    })
}

fn item_attrs(item: &syn::Item) -> &[syn::Attribute] {
    use syn::Item::*;
    match item {
        Const(i) => &i.attrs,
        Enum(i) => &i.attrs,
        ExternCrate(i) => &i.attrs,
        Fn(i) => &i.attrs,
        ForeignMod(i) => &i.attrs,
        Impl(i) => &i.attrs,
        Macro(i) => &i.attrs,
        Mod(i) => &i.attrs,
        Static(i) => &i.attrs,
        Struct(i) => &i.attrs,
        Trait(i) => &i.attrs,
        TraitAlias(i) => &i.attrs,
        Type(i) => &i.attrs,
        Union(i) => &i.attrs,
        Use(i) => &i.attrs,
        _ => &[],
    }
}

fn line(span: Span) -> usize {
    span.start().line
}

/// Walks one file's syntax tree, collecting references and re-exports.
struct Collector<'c> {
    krate: &'c mut Crate,
    /// The file's module.
    file_module: Vec<String>,
    /// The module the visitor is in (the file's, plus any inline modules).
    current: Vec<String>,
    /// The file, relative to the crate root.
    file: PathBuf,
}

impl Collector<'_> {
    /// The absolute path `segments` name from the current module, if they name something of this
    /// crate (`crate::`, `super::`, `self::`, or a child module of the current one).
    fn resolve(&self, segments: &[String]) -> Option<Vec<String>> {
        let first = segments.first()?;
        match first.as_str() {
            "crate" => Some(segments[1..].to_vec()),
            "self" => Some([self.current.as_slice(), &segments[1..]].concat()),
            "super" => {
                let mut base = self.current.clone();
                let mut rest = segments;
                while rest.first().map(String::as_str) == Some("super") {
                    base.pop()?;
                    rest = &rest[1..];
                }
                Some([base.as_slice(), rest].concat())
            }
            _ => {
                let child = [self.current.as_slice(), &segments[..1]].concat();
                self.krate
                    .modules
                    .contains(&child)
                    .then(|| [self.current.as_slice(), segments].concat())
            }
        }
    }

    fn record(&mut self, segments: &[String], line: usize) {
        if let Some(to) = self.resolve(segments) {
            self.krate.references.push(Reference {
                from: self.file_module.clone(),
                to,
                site: Site {
                    file: self.file.clone(),
                    line,
                },
            });
        }
    }

    /// The leaves of a use tree: (full path, name it is bound to, line).
    fn use_leaves(
        tree: &syn::UseTree,
        prefix: &mut Vec<String>,
        first_line: Option<usize>,
        out: &mut Vec<(Vec<String>, Option<String>, usize)>,
    ) {
        match tree {
            syn::UseTree::Path(p) => {
                let l = first_line.unwrap_or_else(|| line(p.ident.span()));
                prefix.push(p.ident.to_string());
                Self::use_leaves(&p.tree, prefix, Some(l), out);
                prefix.pop();
            }
            syn::UseTree::Name(n) => {
                let l = first_line.unwrap_or_else(|| line(n.ident.span()));
                let name = n.ident.to_string();
                if name == "self" {
                    out.push((prefix.clone(), prefix.last().cloned(), l));
                } else {
                    let mut full = prefix.clone();
                    full.push(name.clone());
                    out.push((full, Some(name), l));
                }
            }
            syn::UseTree::Rename(r) => {
                let l = first_line.unwrap_or_else(|| line(r.ident.span()));
                let mut full = prefix.clone();
                if r.ident != "self" {
                    full.push(r.ident.to_string());
                }
                out.push((full, Some(r.rename.to_string()), l));
            }
            syn::UseTree::Glob(g) => {
                let l = first_line.unwrap_or_else(|| line(g.star_token.span));
                out.push((prefix.clone(), None, l));
            }
            syn::UseTree::Group(g) => {
                for t in &g.items {
                    Self::use_leaves(t, prefix, first_line, out);
                }
            }
        }
    }

    /// `crate::a::b`-like sequences in a macro's tokens (`format!`, `matches!`, …).
    fn scan_tokens(&mut self, tokens: TokenStream) {
        let tts: Vec<TokenTree> = tokens.into_iter().collect();
        let mut i = 0;
        while i < tts.len() {
            match &tts[i] {
                TokenTree::Group(g) => self.scan_tokens(g.stream()),
                TokenTree::Ident(id) if id == "crate" || id == "super" || id == "self" => {
                    let mut segments = vec![id.to_string()];
                    let mut j = i + 1;
                    loop {
                        let colons = matches!((tts.get(j), tts.get(j + 1)),
                            (Some(TokenTree::Punct(a)), Some(TokenTree::Punct(b)))
                            if a.as_char() == ':' && b.as_char() == ':');
                        match (colons, tts.get(j + 2)) {
                            (true, Some(TokenTree::Ident(next))) => {
                                segments.push(next.to_string());
                                j += 3;
                            }
                            _ => break,
                        }
                    }
                    if segments.len() > 1 {
                        self.record(&segments, line(id.span()));
                    }
                    i = j;
                    continue;
                }
                _ => {}
            }
            i += 1;
        }
    }
}

impl<'ast> Visit<'ast> for Collector<'_> {
    fn visit_item(&mut self, item: &'ast syn::Item) {
        if !test_only(item_attrs(item)) {
            syn::visit::visit_item(self, item);
        }
    }

    fn visit_item_mod(&mut self, m: &'ast syn::ItemMod) {
        if test_only(&m.attrs) {
            return;
        }
        if let Some((_, items)) = &m.content {
            self.current.push(m.ident.to_string());
            for attr in &m.attrs {
                self.visit_attribute(attr);
            }
            for item in items {
                self.visit_item(item);
            }
            self.current.pop();
        }
    }

    fn visit_impl_item(&mut self, item: &'ast syn::ImplItem) {
        let attrs = match item {
            syn::ImplItem::Const(i) => &i.attrs,
            syn::ImplItem::Fn(i) => &i.attrs,
            syn::ImplItem::Type(i) => &i.attrs,
            syn::ImplItem::Macro(i) => &i.attrs,
            _ => return syn::visit::visit_impl_item(self, item),
        };
        if !test_only(attrs) {
            syn::visit::visit_impl_item(self, item);
        }
    }

    fn visit_trait_item(&mut self, item: &'ast syn::TraitItem) {
        let attrs = match item {
            syn::TraitItem::Const(i) => &i.attrs,
            syn::TraitItem::Fn(i) => &i.attrs,
            syn::TraitItem::Type(i) => &i.attrs,
            syn::TraitItem::Macro(i) => &i.attrs,
            _ => return syn::visit::visit_trait_item(self, item),
        };
        if !test_only(attrs) {
            syn::visit::visit_trait_item(self, item);
        }
    }

    fn visit_field(&mut self, f: &'ast syn::Field) {
        if !test_only(&f.attrs) {
            syn::visit::visit_field(self, f);
        }
    }

    fn visit_variant(&mut self, v: &'ast syn::Variant) {
        if !test_only(&v.attrs) {
            syn::visit::visit_variant(self, v);
        }
    }

    fn visit_stmt(&mut self, s: &'ast syn::Stmt) {
        let skip = match s {
            syn::Stmt::Local(l) => test_only(&l.attrs),
            syn::Stmt::Macro(m) => test_only(&m.attrs),
            _ => false,
        };
        if !skip {
            syn::visit::visit_stmt(self, s);
        }
    }

    fn visit_item_use(&mut self, u: &'ast syn::ItemUse) {
        if u.leading_colon.is_some() {
            return; // `use ::x` names an external crate
        }
        let mut leaves = Vec::new();
        Self::use_leaves(&u.tree, &mut Vec::new(), None, &mut leaves);
        let exported = !matches!(u.vis, syn::Visibility::Inherited);
        for (path, name, l) in leaves {
            let resolved = self.resolve(&path);
            if let (true, Some(to), Some(name)) = (exported, &resolved, name) {
                self.krate
                    .reexports
                    .entry(self.current.clone())
                    .or_default()
                    .insert(name, to.clone());
            }
            self.record(&path, l);
        }
    }

    fn visit_path(&mut self, p: &'ast syn::Path) {
        if p.leading_colon.is_none() {
            let segments: Vec<String> = p.segments.iter().map(|s| s.ident.to_string()).collect();
            if let Some(first) = p.segments.first() {
                self.record(&segments, line(first.ident.span()));
            }
        }
        syn::visit::visit_path(self, p);
    }

    fn visit_macro(&mut self, m: &'ast syn::Macro) {
        self.visit_path(&m.path);
        self.scan_tokens(m.tokens.clone());
    }

    fn visit_attribute(&mut self, a: &'ast syn::Attribute) {
        if a.path().is_ident("doc") {
            return; // doc comments and their links are no dependency
        }
        // Path strings: `#[serde(deserialize_with = "crate::scene::strict::array")]`.
        let mut strings = Vec::new();
        let mut stack: Vec<TokenStream> = Vec::new();
        match &a.meta {
            syn::Meta::List(l) => stack.push(l.tokens.clone()),
            syn::Meta::NameValue(syn::MetaNameValue {
                value:
                    syn::Expr::Lit(syn::ExprLit {
                        lit: syn::Lit::Str(s),
                        ..
                    }),
                ..
            }) => strings.push(s.clone()),
            _ => {}
        }
        while let Some(ts) = stack.pop() {
            for tt in ts {
                match tt {
                    TokenTree::Group(g) => stack.push(g.stream()),
                    TokenTree::Literal(lit) => {
                        if let Ok(s) = syn::parse2::<syn::LitStr>(TokenTree::Literal(lit).into()) {
                            strings.push(s);
                        }
                    }
                    _ => {}
                }
            }
        }
        for s in strings {
            let text = s.value();
            let segments: Vec<String> = text.split("::").map(|x| x.trim().to_string()).collect();
            let path_like = segments.len() > 1
                && segments
                    .iter()
                    .all(|x| !x.is_empty() && x.chars().all(|c| c.is_alphanumeric() || c == '_'));
            if path_like && matches!(segments[0].as_str(), "crate" | "super" | "self") {
                self.record(&segments, line(s.span()));
            }
        }
    }
}

/// The file of module `name` declared in `dir_of_children`: `name.rs` or `name/mod.rs`.
fn module_file(dir_of_children: &Path, name: &str) -> Option<PathBuf> {
    let flat = dir_of_children.join(format!("{name}.rs"));
    let folder = dir_of_children.join(name).join("mod.rs");
    [flat, folder].into_iter().find(|p| p.is_file())
}

/// Parses the library whose root file is `root/src/lib.rs`, following its `mod x;` declarations
/// (test-only ones excepted). Returns the crate and the files it read.
fn parse_crate(root: &Path) -> Result<(Crate, BTreeSet<PathBuf>), String> {
    let mut krate = Crate::default();
    let mut files: Vec<(Vec<String>, PathBuf, syn::File)> = Vec::new();
    let mut queue: VecDeque<(Vec<String>, PathBuf)> =
        VecDeque::from([(Vec::new(), root.join("src/lib.rs"))]);
    while let Some((module, path)) = queue.pop_front() {
        let text =
            std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let file = syn::parse_file(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        if test_only(&file.attrs) {
            continue;
        }
        krate.modules.insert(module.clone());
        // Children of `lib.rs` and `x/mod.rs` live beside them; those of `x.rs` in `x/`.
        let is_root = path
            .file_name()
            .is_some_and(|n| n == "mod.rs" || n == "lib.rs");
        let dir = match (is_root, path.parent()) {
            (true, Some(p)) => p.to_path_buf(),
            (false, Some(p)) => p.join(path.file_stem().unwrap_or_default()),
            (_, None) => return Err(format!("{}: no folder", path.display())),
        };
        for item in &file.items {
            if let syn::Item::Mod(m) = item {
                if m.content.is_none() && !test_only(&m.attrs) {
                    let name = m.ident.to_string();
                    let child = module_file(&dir, &name)
                        .ok_or_else(|| format!("{}: no file for `mod {name};`", path.display()))?;
                    let mut child_module = module.clone();
                    child_module.push(name);
                    queue.push_back((child_module, child));
                }
            }
        }
        files.push((module, path, file));
    }
    let mut read = BTreeSet::new();
    for (module, path, file) in &files {
        let rel = path.strip_prefix(root).unwrap_or(path).to_path_buf();
        let mut c = Collector {
            krate: &mut krate,
            file_module: module.clone(),
            current: module.clone(),
            file: rel.clone(),
        };
        for attr in &file.attrs {
            c.visit_attribute(attr);
        }
        for item in &file.items {
            c.visit_item(item);
        }
        read.insert(path.clone());
    }
    Ok((krate, read))
}

/// The file module `path` (absolute, from the crate root) lies in, following re-exports
/// (`crate::scene::Invalid` is `crate::validate::Invalid`).
fn target_module(krate: &Crate, path: &[String]) -> Vec<String> {
    let mut path = path.to_vec();
    for _ in 0..32 {
        let depth = (0..=path.len())
            .rev()
            .find(|&k| krate.modules.contains(&path[..k]))
            .unwrap_or(0);
        let module = path[..depth].to_vec();
        let followed = path.get(depth).and_then(|name| {
            krate
                .reexports
                .get(&module)
                .and_then(|names| names.get(name))
        });
        match followed {
            Some(to) if to[..] != path[..] => {
                path = [to.as_slice(), &path[depth + 1..]].concat();
            }
            _ => return module,
        }
    }
    Vec::new()
}

/// The module graphs of every folder: `""` holds the top-level modules, `"scene"` the submodules
/// of `src/scene/`, `"estimate::fill"` those of `src/estimate/fill/`.
fn folder_graphs(krate: &Crate) -> BTreeMap<String, Graph> {
    let mut graphs: BTreeMap<String, Graph> = BTreeMap::new();
    for r in &krate.references {
        let to = target_module(krate, &r.to);
        let common = r.from.iter().zip(&to).take_while(|(a, b)| a == b).count();
        if common < r.from.len() && common < to.len() {
            graphs
                .entry(r.from[..common].join("::"))
                .or_default()
                .entry(r.from[common].clone())
                .or_default()
                .entry(to[common].clone())
                .or_default()
                .push(r.site.clone());
        }
    }
    for graph in graphs.values_mut() {
        for sites in graph.values_mut().flat_map(|m| m.values_mut()) {
            sites.sort();
            sites.dedup();
        }
    }
    graphs
}

/// The strongly connected components of `graph` with more than one module (Tarjan).
fn tangles(graph: &Graph) -> Vec<BTreeSet<String>> {
    struct State<'g> {
        graph: &'g Graph,
        index: BTreeMap<&'g str, usize>,
        low: BTreeMap<&'g str, usize>,
        stack: Vec<&'g str>,
        on_stack: BTreeSet<&'g str>,
        out: Vec<BTreeSet<String>>,
    }
    fn connect<'g>(s: &mut State<'g>, v: &'g str) {
        let i = s.index.len();
        s.index.insert(v, i);
        s.low.insert(v, i);
        s.stack.push(v);
        s.on_stack.insert(v);
        let graph = s.graph;
        for w in graph.get(v).into_iter().flat_map(|m| m.keys()) {
            let w = w.as_str();
            if !s.index.contains_key(w) {
                connect(s, w);
                let lw = s.low[w];
                let lv = s.low.get_mut(v).expect("visited");
                *lv = (*lv).min(lw);
            } else if s.on_stack.contains(w) {
                let iw = s.index[w];
                let lv = s.low.get_mut(v).expect("visited");
                *lv = (*lv).min(iw);
            }
        }
        if s.low[v] == s.index[v] {
            let mut component = BTreeSet::new();
            while let Some(w) = s.stack.pop() {
                s.on_stack.remove(w);
                component.insert(w.to_string());
                if w == v {
                    break;
                }
            }
            if component.len() > 1 {
                s.out.push(component);
            }
        }
    }
    let mut s = State {
        graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        out: Vec::new(),
    };
    let nodes: BTreeSet<&str> = graph
        .iter()
        .flat_map(|(a, m)| std::iter::once(a.as_str()).chain(m.keys().map(String::as_str)))
        .collect();
    for v in nodes {
        if !s.index.contains_key(v) {
            connect(&mut s, v);
        }
    }
    s.out
}

/// A shortest cycle through the first module of `component`: `[a, b, …, a]`.
fn cycle_in(graph: &Graph, component: &BTreeSet<String>) -> Vec<String> {
    let Some(start) = component.iter().next() else {
        return Vec::new();
    };
    let mut came_from: BTreeMap<&str, &str> = BTreeMap::new();
    let mut queue = VecDeque::from([start.as_str()]);
    while let Some(v) = queue.pop_front() {
        for w in graph.get(v).into_iter().flat_map(|m| m.keys()) {
            if !component.contains(w) {
                continue;
            }
            if w == start {
                let mut path = vec![start.clone(), v.to_string()];
                let mut at = v;
                while at != start {
                    at = came_from[at];
                    path.push(at.to_string());
                }
                path.reverse();
                return path;
            }
            if !came_from.contains_key(w.as_str()) {
                came_from.insert(w.as_str(), v);
                queue.push_back(w);
            }
        }
    }
    Vec::new()
}

/// `name` qualified by its folder (`scene::build`; top-level modules as they are).
fn qualified(folder: &str, name: &str) -> String {
    if folder.is_empty() {
        name.to_string()
    } else {
        format!("{folder}::{name}")
    }
}

/// The sites of edge `from -> to`, a few of them.
fn sites_of(graph: &Graph, from: &str, to: &str) -> String {
    let sites = &graph[from][to];
    let shown: Vec<String> = sites.iter().take(4).map(Site::to_string).collect();
    let more = sites.len().saturating_sub(4);
    if more > 0 {
        format!("{} and {more} more", shown.join(", "))
    } else {
        shown.join(", ")
    }
}

/// One message per cycle of any folder, except cycles inside an entry of `allowed`; the allowed
/// ones come back in the second list.
fn cycle_report(
    graphs: &BTreeMap<String, Graph>,
    allowed: &[&[&str]],
) -> (Vec<String>, Vec<String>) {
    let (mut failures, mut known) = (Vec::new(), Vec::new());
    for (folder, graph) in graphs {
        for component in tangles(graph) {
            let cycle = cycle_in(graph, &component);
            let mut message = format!(
                "cycle{}: {}",
                if folder.is_empty() {
                    " between top-level modules".to_string()
                } else {
                    format!(" inside `{folder}`")
                },
                cycle
                    .iter()
                    .map(|m| qualified(folder, m))
                    .collect::<Vec<_>>()
                    .join(" -> ")
            );
            for pair in cycle.windows(2) {
                message.push_str(&format!(
                    "\n    {} -> {}: {}",
                    qualified(folder, &pair[0]),
                    qualified(folder, &pair[1]),
                    sites_of(graph, &pair[0], &pair[1])
                ));
            }
            if component.len() > cycle.len().saturating_sub(1) {
                message.push_str(&format!(
                    "\n    (one cycle of the tangle {{{}}})",
                    component
                        .iter()
                        .map(|m| qualified(folder, m))
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
            let excused = allowed.iter().any(|set| {
                component
                    .iter()
                    .all(|m| set.contains(&qualified(folder, m).as_str()))
            });
            if excused {
                known.push(message);
            } else {
                failures.push(message);
            }
        }
    }
    (failures, known)
}

/// One message per top-level edge that does not go down the layers of `layers` (or leaves a
/// module out of the table), except the edges of `allowed`.
fn layer_report(top: &Graph, layers: &[&[&str]], allowed: &[(&str, &str)]) -> Vec<String> {
    let layer_of = |m: &str| layers.iter().position(|l| l.contains(&m));
    let mut failures = Vec::new();
    let mut unknown = BTreeSet::new();
    for (from, tos) in top {
        for to in tos.keys() {
            for m in [from, to] {
                if layer_of(m).is_none() {
                    unknown.insert(m.clone());
                }
            }
            let (Some(a), Some(b)) = (layer_of(from), layer_of(to)) else {
                continue;
            };
            if b >= a && !allowed.contains(&(from.as_str(), to.as_str())) {
                failures.push(format!(
                    "`{from}` (layer {}) uses `{to}` (layer {}): a module may use only the layers below its own\n    {from} -> {to}: {}",
                    a + 1,
                    b + 1,
                    sites_of(top, from, to)
                ));
            }
        }
    }
    for m in unknown {
        failures.push(format!(
            "top-level module `{m}` is not in the layer table of tests/it/module_layers.rs (and docs/architecture.md): give it a layer"
        ));
    }
    failures
}

fn repository() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn the_modules_form_no_cycle_and_go_down_the_layers() {
    let root = repository();
    let (krate, read) = parse_crate(&root).unwrap();
    // Every library file was read: a file the walk missed would hide its edges.
    let binary = ["src/main.rs"].map(|f| root.join(f));
    let mut missed = Vec::new();
    let mut folders = vec![root.join("src")];
    while let Some(dir) = folders.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                folders.push(path);
            } else if path.extension().is_some_and(|e| e == "rs")
                && !read.contains(&path)
                && !binary.contains(&path)
            {
                missed.push(path.strip_prefix(&root).unwrap().display().to_string());
            }
        }
    }
    assert!(
        missed.is_empty(),
        "files under src/ that no `mod` declaration reaches (dead, or test-only from a parent's `#[cfg(test)] mod`): {missed:?}"
    );
    assert!(
        krate.references.len() > 500,
        "only {} crate paths found: the collector is broken",
        krate.references.len()
    );

    let graphs = folder_graphs(&krate);
    // No exceptions: every cycle and every edge up the layers fails.
    let (mut failures, known) = cycle_report(&graphs, &[]);
    let empty = Graph::new();
    failures.extend(layer_report(graphs.get("").unwrap_or(&empty), LAYERS, &[]));
    assert!(known.is_empty());
    assert!(
        failures.is_empty(),
        "the module layering is broken:\n\n{}\n",
        failures.join("\n\n")
    );
}

/// A graph from `(from, to)` pairs, each edge at `x.rs:<its index>`.
fn synthetic(edges: &[(&str, &str)]) -> Graph {
    let mut g = Graph::new();
    for (i, (a, b)) in edges.iter().enumerate() {
        g.entry(a.to_string())
            .or_default()
            .entry(b.to_string())
            .or_default()
            .push(Site {
                file: PathBuf::from("x.rs"),
                line: i + 1,
            });
    }
    g
}

#[test]
fn a_synthetic_cycle_is_caught_and_spelled_out() {
    let g = synthetic(&[("a", "b"), ("b", "c"), ("c", "a"), ("c", "d"), ("d", "e")]);
    let graphs = BTreeMap::from([("m".to_string(), g.clone())]);
    let (failures, known) = cycle_report(&graphs, &[]);
    assert_eq!(failures.len(), 1, "{failures:?}");
    assert!(known.is_empty());
    let f = &failures[0];
    assert!(f.contains("m::a -> m::b -> m::c -> m::a"), "{f}");
    assert!(f.contains("m::c -> m::a: x.rs:3"), "{f}");
    // An allow-list excuses exactly the modules it names.
    let (failures, known) = cycle_report(&graphs, &[&["m::a", "m::b", "m::c"]]);
    assert!(failures.is_empty() && known.len() == 1);
    let (failures, _) = cycle_report(&graphs, &[&["m::a", "m::b"]]);
    assert_eq!(failures.len(), 1);
    // No cycle, no report.
    let dag = BTreeMap::from([(String::new(), synthetic(&[("a", "b"), ("b", "c")]))]);
    assert!(cycle_report(&dag, &[]).0.is_empty());
}

#[test]
fn an_edge_up_or_sideways_the_layers_is_caught() {
    let layers: &[&[&str]] = &[&["leaf", "other_leaf"], &["mid"], &["top"]];
    let g = synthetic(&[("top", "leaf"), ("mid", "top"), ("leaf", "other_leaf")]);
    let failures = layer_report(&g, layers, &[]);
    assert_eq!(failures.len(), 2, "{failures:?}");
    assert!(failures[0].contains("`leaf` (layer 1) uses `other_leaf` (layer 1)"));
    assert!(failures[1].contains("`mid` (layer 2) uses `top` (layer 3)"));
    assert!(failures[1].contains("mid -> top: x.rs:2"));
    assert_eq!(
        layer_report(&g, layers, &[("mid", "top"), ("leaf", "other_leaf")]),
        Vec::<String>::new()
    );
    let unknown = layer_report(&synthetic(&[("top", "new")]), layers, &[]);
    assert!(
        unknown[0].contains("`new` is not in the layer table"),
        "{unknown:?}"
    );
}

#[test]
fn the_collector_follows_every_kind_of_path_and_skips_test_code() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("src");
    std::fs::create_dir_all(src.join("b")).unwrap();
    let write = |p: &str, t: &str| std::fs::write(src.join(p), t).unwrap();
    write(
        "lib.rs",
        "pub mod a;\npub mod b;\npub mod c;\npub mod d;\n#[cfg(test)]\nmod e;\n",
    );
    // a -> b through a re-export of b's child, a -> c in a macro, nothing through a test or a doc.
    write(
        "a.rs",
        "//! [`crate::d::X`]\nuse crate::b::Thing;\npub fn f() { let _ = format!(\"{}\", crate::c::N); }\n#[cfg(test)]\nmod tests { use crate::d::X; }\n#[test]\nfn t() { crate::d::g(); }\n",
    );
    write("b/mod.rs", "mod inner;\npub use inner::Thing;\n");
    // b::inner -> a through `super::super`, d via a serde path string.
    write(
        "b/inner.rs",
        "pub struct Thing;\nfn g() { super::super::a::f(); }\n#[derive(serde::Deserialize)]\nstruct S { #[serde(deserialize_with = \"crate::d::de\")] x: u32 }\n",
    );
    write(
        "c.rs",
        "pub const N: u32 = 1;\n#[cfg(not(test))]\npub fn h() -> u32 { self::N + crate::d::M }\n",
    );
    write("d.rs", "pub const M: u32 = 2;\n");
    write("e.rs", "use crate::a::f;\n");
    let (krate, read) = parse_crate(dir.path()).unwrap();
    assert_eq!(read.len(), 6, "e.rs is test-only: {read:?}");
    let graphs = folder_graphs(&krate);
    let top = &graphs[""];
    let edges: BTreeSet<(String, String)> = top
        .iter()
        .flat_map(|(a, m)| m.keys().map(|b| (a.clone(), b.clone())))
        .collect();
    let expected: BTreeSet<(String, String)> =
        [("a", "b"), ("a", "c"), ("b", "a"), ("b", "d"), ("c", "d")]
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect();
    assert_eq!(edges, expected);
    assert_eq!(top["a"]["b"][0].to_string(), "src/a.rs:2");
    assert_eq!(top["b"]["a"][0].to_string(), "src/b/inner.rs:2");
    let (failures, _) = cycle_report(&graphs, &[]);
    assert!(
        failures.len() == 1 && failures[0].contains("a -> b -> a"),
        "{failures:?}"
    );
}

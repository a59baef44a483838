//! The claims of `docs/architecture.md` that reading files can check, against the workspace's
//! `Cargo.toml` files and Rust sources: the crate-edge table, the third-party table, the crates that
//! depend on no workspace crate, the names table, where `pulp` and `unsafe_code` may appear, and
//! faer's `Par::Seq`.
//!
//! Each test collects every mismatch and fails once, naming the file, the crate and the edge.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const DOC: &str = "docs/architecture.md";

/// The workspace root (xtask's parent folder).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask has a parent folder")
        .to_path_buf()
}

fn read(rel: &str) -> String {
    let path = root().join(rel);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn parse_toml(rel: &str) -> toml::Table {
    read(rel)
        .parse::<toml::Table>()
        .unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// One workspace member.
struct Member {
    /// The package name (`tautline-cli`, `xtask`).
    name: String,
    /// Its folder, relative to the root (`crates/cli`).
    dir: String,
    manifest: toml::Table,
}

impl Member {
    fn manifest_path(&self) -> String {
        format!("{}/Cargo.toml", self.dir)
    }

    fn is_library(&self) -> bool {
        root().join(&self.dir).join("src/lib.rs").is_file()
    }

    /// Every dependency table of the manifest with its label: `[dependencies]`,
    /// `[dev-dependencies]`, `[build-dependencies]` and their `[target.'cfg'.*]` forms.
    fn dependency_tables(&self) -> Vec<(String, Kind, &toml::Table)> {
        fn push<'a>(
            out: &mut Vec<(String, Kind, &'a toml::Table)>,
            prefix: &str,
            t: &'a toml::Table,
        ) {
            for (key, kind) in [
                ("dependencies", Kind::Normal),
                ("dev-dependencies", Kind::Dev),
                ("build-dependencies", Kind::Build),
            ] {
                if let Some(deps) = t.get(key).and_then(toml::Value::as_table) {
                    out.push((format!("[{prefix}{key}]"), kind, deps));
                }
            }
        }
        let mut out = Vec::new();
        push(&mut out, "", &self.manifest);
        if let Some(targets) = self.manifest.get("target").and_then(toml::Value::as_table) {
            for (cfg, t) in targets {
                if let Some(t) = t.as_table() {
                    push(&mut out, &format!("target.'{cfg}'."), t);
                }
            }
        }
        out
    }

    /// The package names this member declares, by table.
    fn dependencies(&self) -> Vec<(String, Kind, String)> {
        let mut out = Vec::new();
        for (label, kind, deps) in self.dependency_tables() {
            for (key, value) in deps {
                let package = value
                    .get("package")
                    .and_then(toml::Value::as_str)
                    .unwrap_or(key);
                out.push((label.clone(), kind, package.to_owned()));
            }
        }
        out
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Normal,
    Dev,
    Build,
}

/// The members of the root `Cargo.toml` (`"crates/*"` expanded to the folders holding a
/// `Cargo.toml`).
fn members() -> Vec<Member> {
    let ws = parse_toml("Cargo.toml");
    let patterns = ws["workspace"]["members"]
        .as_array()
        .expect("Cargo.toml: workspace.members is a list");
    let mut dirs = Vec::new();
    for p in patterns {
        let p = p.as_str().expect("Cargo.toml: a member is a string");
        if let Some(parent) = p.strip_suffix("/*") {
            let mut found: Vec<String> = std::fs::read_dir(root().join(parent))
                .unwrap_or_else(|e| panic!("{parent}: {e}"))
                .map(|e| {
                    e.expect("folder entry")
                        .file_name()
                        .into_string()
                        .expect("UTF-8 name")
                })
                .filter(|n| root().join(parent).join(n).join("Cargo.toml").is_file())
                .map(|n| format!("{parent}/{n}"))
                .collect();
            found.sort();
            dirs.extend(found);
        } else {
            dirs.push(p.to_owned());
        }
    }
    dirs.into_iter()
        .map(|dir| {
            let manifest = parse_toml(&format!("{dir}/Cargo.toml"));
            let name = manifest["package"]["name"]
                .as_str()
                .unwrap_or_else(|| panic!("{dir}/Cargo.toml: package.name"))
                .to_owned();
            Member {
                name,
                dir,
                manifest,
            }
        })
        .collect()
}

/// The rows of the Markdown table whose header line is `header`, as trimmed cells. A cell's text
/// may hold `|` inside code spans only after the columns a test reads, so a plain split is enough
/// for those columns.
fn table_rows(doc: &str, header: &str) -> Vec<Vec<String>> {
    let mut lines = doc.lines().skip_while(|l| l.trim() != header);
    assert!(
        lines.next().is_some(),
        "{DOC}: no table with the header `{header}`"
    );
    lines
        .skip(1) // |---|---|
        .take_while(|l| l.trim_start().starts_with('|'))
        .map(|l| {
            l.trim()
                .trim_start_matches('|')
                .split('|')
                .map(|c| c.trim().to_owned())
                .collect()
        })
        .collect()
}

/// The code spans (`...`) of a piece of Markdown.
fn code_spans(text: &str) -> Vec<String> {
    text.split('`')
        .enumerate()
        .filter(|(i, _)| i % 2 == 1)
        .map(|(_, s)| s.to_owned())
        .collect()
}

/// A short crate name of the doc (`control`, `xtask`) as its package name.
fn package_of(short: &str, members: &[Member]) -> Option<String> {
    let short = short.trim().trim_matches('`');
    [format!("tautline-{short}"), short.to_owned()]
        .into_iter()
        .find(|n| members.iter().any(|m| &m.name == n))
}

/// A list cell of short crate names (`control, dynamics` or `none`) as package names; an unknown
/// name is an error naming the row.
fn crate_list(
    cell: &str,
    row: &str,
    members: &[Member],
    errors: &mut Vec<String>,
) -> BTreeSet<String> {
    if cell == "none" {
        return BTreeSet::new();
    }
    cell.split(',')
        .filter_map(|s| {
            let p = package_of(s, members);
            if p.is_none() {
                errors.push(format!(
                    "{DOC}: row `{row}` names `{}`, which is no workspace crate",
                    s.trim()
                ));
            }
            p
        })
        .collect()
}

/// Whether the doc says `phrase`, whatever the line breaks.
fn says(doc: &str, phrase: &str) -> bool {
    let flat = |t: &str| t.split_whitespace().collect::<Vec<_>>().join(" ");
    flat(doc).contains(&flat(phrase))
}

fn fail_on(errors: Vec<String>) {
    assert!(errors.is_empty(), "\n{}\n", errors.join("\n"));
}

/// The crate-edge table ("| crate | uses (workspace crates) | for |") lists exactly the workspace
/// crates each `Cargo.toml` declares as normal dependencies, and no workspace crate is a dev- or
/// build-dependency of another, as the doc says.
#[test]
fn the_crate_edge_table_is_the_cargo_toml_edges() {
    let doc = read(DOC);
    let members = members();
    let names: BTreeSet<&str> = members.iter().map(|m| m.name.as_str()).collect();
    let mut errors = Vec::new();

    assert!(
        says(&doc, "(no workspace crate is a dev-dependency of another)"),
        "{DOC}: the sentence \"(no workspace crate is a dev-dependency of another)\" this test checks is gone"
    );

    let mut listed: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for row in table_rows(&doc, "| crate | uses (workspace crates) | for |") {
        let Some(krate) = code_spans(&row[0]).into_iter().next() else {
            errors.push(format!("{DOC}: crate-edge row `{}` names no crate", row[0]));
            continue;
        };
        if !names.contains(krate.as_str()) {
            errors.push(format!(
                "{DOC}: the crate-edge table has a row for `{krate}`, which is no workspace member"
            ));
            continue;
        }
        let uses = crate_list(&row[1], &row[0], &members, &mut errors);
        listed.entry(krate).or_default().extend(uses);
    }

    for m in &members {
        let Some(doc_uses) = listed.get(&m.name) else {
            errors.push(format!(
                "{DOC}: the crate-edge table has no row for `{}`",
                m.name
            ));
            continue;
        };
        let mut declared = BTreeSet::new();
        for (table, kind, dep) in m.dependencies() {
            if !names.contains(dep.as_str()) {
                continue;
            }
            match kind {
                Kind::Normal => {
                    declared.insert(dep);
                }
                Kind::Dev | Kind::Build => errors.push(format!(
                    "{}: `{}` declares the workspace crate `{dep}` in {table}, but {DOC} says no \
                     workspace crate is a dev-dependency of another",
                    m.manifest_path(),
                    m.name
                )),
            }
        }
        for dep in declared.difference(doc_uses) {
            errors.push(format!(
                "{}: `{}` depends on `{dep}`, but the crate-edge table of {DOC} does not list the \
                 edge `{}` -> `{dep}`",
                m.manifest_path(),
                m.name,
                m.name
            ));
        }
        for dep in doc_uses.difference(&declared) {
            errors.push(format!(
                "{DOC}: the crate-edge table lists the edge `{}` -> `{dep}`, but {} does not \
                 declare `{dep}`",
                m.name,
                m.manifest_path()
            ));
        }
    }
    fail_on(errors);
}

/// The third-party table ("| dependency | crates | for |"): a listed dependency is declared (in any
/// dependency table) by exactly the crates listed for it.
#[test]
fn third_party_crates_have_only_their_listed_users() {
    let doc = read(DOC);
    let members = members();
    let mut errors = Vec::new();

    let mut allowed: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for row in table_rows(&doc, "| dependency | crates | for |") {
        let Some(dep) = code_spans(&row[0]).into_iter().next() else {
            errors.push(format!(
                "{DOC}: third-party row `{}` names no dependency",
                row[0]
            ));
            continue;
        };
        let users = crate_list(&row[1], &row[0], &members, &mut errors);
        allowed.insert(dep, users);
    }
    for dep in ["faer", "plotters", "pulp", "rayon"] {
        if !allowed.contains_key(dep) {
            errors.push(format!(
                "{DOC}: the third-party table has no row for `{dep}`"
            ));
        }
    }

    for (dep, users) in &allowed {
        for m in &members {
            let tables: Vec<String> = m
                .dependencies()
                .into_iter()
                .filter(|(_, _, d)| d == dep)
                .map(|(table, _, _)| table)
                .collect();
            let listed = users.contains(&m.name);
            if !tables.is_empty() && !listed {
                errors.push(format!(
                    "{}: `{}` declares `{dep}` in {}, but {DOC} allows `{dep}` only for {}",
                    m.manifest_path(),
                    m.name,
                    tables.join(", "),
                    users.iter().cloned().collect::<Vec<_>>().join(", ")
                ));
            }
            if tables.is_empty() && listed {
                errors.push(format!(
                    "{DOC}: the third-party table lists `{}` for `{dep}`, but {} does not declare \
                     `{dep}`",
                    m.name,
                    m.manifest_path()
                ));
            }
        }
    }
    fail_on(errors);
}

/// "`dynamics`, `stability`, `hho` and `model` depend on no other workspace crate": the crates
/// that sentence names declare no workspace crate in any dependency table.
#[test]
fn the_leaf_crates_depend_on_no_workspace_crate() {
    let doc = read(DOC);
    let members = members();
    let names: BTreeSet<&str> = members.iter().map(|m| m.name.as_str()).collect();
    let claim = "depend on no other workspace crate.";
    let end = doc
        .find(claim)
        .unwrap_or_else(|| panic!("{DOC}: the sentence \"... {claim}\" is gone"));
    let start = doc[..end].rfind("\n\n").map_or(0, |i| i + 2);
    let leaves = code_spans(&doc[start..end]);
    assert!(!leaves.is_empty(), "{DOC}: \"{claim}\" names no crate");

    let mut errors = Vec::new();
    for short in &leaves {
        let Some(m) =
            package_of(short, &members).and_then(|p| members.iter().find(|m| m.name == p))
        else {
            errors.push(format!(
                "{DOC}: \"{claim}\" names `{short}`, which is no workspace crate"
            ));
            continue;
        };
        for (table, _, dep) in m.dependencies() {
            if names.contains(dep.as_str()) {
                errors.push(format!(
                    "{}: `{}` declares the workspace crate `{dep}` in {table}, but {DOC} says it \
                     depends on no other workspace crate",
                    m.manifest_path(),
                    m.name
                ));
            }
        }
    }
    fail_on(errors);
}

/// Every `.rs` file under `dir` (relative to the root), relative paths, sorted.
fn rust_files(dir: &str) -> Vec<String> {
    fn walk(path: &Path, rel: &str, out: &mut Vec<String>) {
        let Ok(entries) = std::fs::read_dir(path) else {
            return;
        };
        for e in entries {
            let e = e.expect("folder entry");
            let name = e.file_name().into_string().expect("UTF-8 name");
            let rel = format!("{rel}/{name}");
            let ty = e.file_type().expect("file type");
            if ty.is_dir() {
                walk(&e.path(), &rel, out);
            } else if name.ends_with(".rs") {
                out.push(rel);
            }
        }
    }
    let mut out = Vec::new();
    walk(&root().join(dir), dir, &mut out);
    out.sort();
    out
}

/// The public types and traits a library crate's `src/` declares (`pub struct|enum|trait|type`
/// at the start of a line), with the file of each.
fn public_types(m: &Member) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for file in rust_files(&format!("{}/src", m.dir)) {
        for line in read(&file).lines() {
            let line = line.trim_start();
            for kw in ["pub struct ", "pub enum ", "pub trait ", "pub type "] {
                if let Some(rest) = line.strip_prefix(kw) {
                    let name: String = rest
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if !name.is_empty() {
                        out.push((name, file.clone()));
                    }
                }
            }
        }
    }
    out
}

/// "One name means one thing": no two library crates declare a public type or trait of the same
/// name, and each name of the names table ("| names | crate | what they are |") is declared by
/// the crate the table gives.
#[test]
fn one_name_means_one_thing() {
    let doc = read(DOC);
    let members = members();
    let mut errors = Vec::new();

    let mut owners: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    for m in members.iter().filter(|m| m.is_library()) {
        for (name, file) in public_types(m) {
            owners
                .entry(name)
                .or_default()
                .entry(m.name.clone())
                .or_insert(file);
        }
    }
    for (name, by_crate) in &owners {
        if by_crate.len() > 1 {
            errors.push(format!(
                "`{name}` is declared public by several crates: {}",
                by_crate
                    .iter()
                    .map(|(c, f)| format!("`{c}` ({f})"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    }

    let rows = table_rows(&doc, "| names | crate | what they are |");
    assert!(!rows.is_empty(), "{DOC}: the names table is empty");
    for row in rows {
        let Some(owner) = package_of(&row[1], &members) else {
            errors.push(format!(
                "{DOC}: the names row `{}` gives `{}`, which is no workspace crate",
                row[0], row[1]
            ));
            continue;
        };
        for name in code_spans(&row[0]) {
            match owners.get(&name) {
                Some(by_crate) if by_crate.contains_key(&owner) => {}
                Some(by_crate) => errors.push(format!(
                    "{DOC}: the names table gives `{name}` to `{owner}`, but it is declared by {}",
                    by_crate.keys().cloned().collect::<Vec<_>>().join(", ")
                )),
                None => errors.push(format!(
                    "{DOC}: the names table gives `{name}` to `{owner}`, but no library crate \
                     declares a public `{name}`"
                )),
            }
        }
    }
    fail_on(errors);
}

/// Every Rust file of the workspace's members but this one (which names what it looks for).
fn workspace_rust_files(members: &[Member]) -> Vec<String> {
    members
        .iter()
        .flat_map(|m| rust_files(&m.dir))
        .filter(|f| f != "xtask/tests/architecture.rs")
        .collect()
}

/// "`lanes` and `oracle/lanes.rs` (the only SIMD code, through `pulp`, which no other Rust file
/// names ...)".
#[test]
fn only_the_lane_modules_name_pulp() {
    let doc = read(DOC);
    assert!(
        says(
            &doc,
            "`lanes` and `oracle/lanes.rs` (the only SIMD code, through `pulp`, which no other \
             Rust file names",
        ),
        "{DOC}: the sentence on the only SIMD code this test checks is gone"
    );
    let allowed = |f: &str| {
        f == "crates/control/src/lanes.rs"
            || f.starts_with("crates/control/src/lanes/")
            || f == "crates/control/src/oracle/lanes.rs"
    };
    let errors: Vec<String> = workspace_rust_files(&members())
        .into_iter()
        .filter(|f| !allowed(f) && read(f).contains("pulp"))
        .map(|f| format!("{f}: names `pulp`, but {DOC} says only control's lane modules do"))
        .collect();
    fail_on(errors);
}

/// "No `unsafe` in a library or binary: the workspace lints deny `unsafe_code` and every crate
/// inherits them; the one file that allows it is a test's counting allocator".
#[test]
fn unsafe_code_is_denied_everywhere_but_one_test() {
    let members = members();
    let ws = parse_toml("Cargo.toml");
    let mut errors = Vec::new();
    let deny = ws
        .get("workspace")
        .and_then(|w| w.get("lints"))
        .and_then(|l| l.get("rust"))
        .and_then(|r| r.get("unsafe_code"))
        .and_then(toml::Value::as_str);
    if deny != Some("deny") {
        errors.push(format!(
            "Cargo.toml: [workspace.lints.rust] unsafe_code is {deny:?}, but {DOC} says \"deny\""
        ));
    }
    for m in &members {
        let inherits = m
            .manifest
            .get("lints")
            .and_then(|l| l.get("workspace"))
            .and_then(toml::Value::as_bool);
        if inherits != Some(true) {
            errors.push(format!(
                "{}: `{}` does not inherit the workspace lints ([lints] workspace = true)",
                m.manifest_path(),
                m.name
            ));
        }
    }
    for f in workspace_rust_files(&members) {
        if f != "crates/control/tests/alloc_free.rs" && read(&f).contains("unsafe_code") {
            errors.push(format!(
                "{f}: names the `unsafe_code` lint, but {DOC} says only \
                 crates/control/tests/alloc_free.rs allows it"
            ));
        }
    }
    fail_on(errors);
}

/// "faer is always called with `Par::Seq`" (stability).
#[test]
fn faer_runs_sequentially() {
    let mut errors = Vec::new();
    for f in rust_files("crates/stability/src") {
        for (i, line) in read(&f).lines().enumerate() {
            let mut rest = line;
            while let Some(at) = rest.find("Par::") {
                rest = &rest[at + "Par::".len()..];
                if !rest.starts_with("Seq") {
                    errors.push(format!(
                        "{f}:{}: faer's `Par::` other than `Par::Seq`, but {DOC} says faer is \
                         always called with `Par::Seq`",
                        i + 1
                    ));
                }
            }
        }
    }
    fail_on(errors);
}

/// "No other library implements `Plant` (dynamics' own tests and examples aside)": outside
/// `dynamics`, only `control` and `planar` implement the driver's `Plant` in their `src/`.
#[test]
fn only_control_and_planar_implement_plant() {
    let doc = read(DOC);
    assert!(
        says(&doc, "No other library implements `Plant`"),
        "{DOC}: the sentence on which libraries implement `Plant` this test checks is gone"
    );
    let mut errors = Vec::new();
    for m in members() {
        if ["tautline-dynamics", "tautline-control", "tautline-planar"].contains(&m.name.as_str()) {
            continue;
        }
        for f in rust_files(&format!("{}/src", m.dir)) {
            for (i, line) in read(&f).lines().enumerate() {
                let l = line.trim_start();
                if l.starts_with("impl")
                    && (l.contains(" Plant<") || l.contains("::Plant<"))
                    && l.contains(" for ")
                {
                    errors.push(format!(
                        "{f}:{}: `{}` implements `Plant`, but {DOC} says only `control` and \
                         `planar` do",
                        i + 1,
                        m.name
                    ));
                }
            }
        }
    }
    fail_on(errors);
}

/// "Only `loops` knows the RTDC/RC structure ... `count` and `certificate` read only the
/// quasi-polynomial and match on no controller".
#[test]
fn only_loops_knows_the_controllers_of_the_linear_loop() {
    let doc = read(DOC);
    assert!(
        says(
            &doc,
            "`count` and `certificate` read only the quasi-polynomial and match on no controller",
        ),
        "{DOC}: the sentence on the stability crate's controllers this test checks is gone"
    );
    let errors: Vec<String> = rust_files("crates/stability/src")
        .into_iter()
        // `guub` is Theorem 1, whose subject is RTDC's gains; `lib.rs` re-exports the gains.
        .filter(|f| {
            !["/loops.rs", "/guub.rs", "/lib.rs"]
                .iter()
                .any(|e| f.ends_with(e))
        })
        .flat_map(|f| {
            let all = read(&f);
            // A file's unit tests may build any loop.
            let text = all
                .split("#[cfg(test)]\nmod tests")
                .next()
                .unwrap_or_default();
            ["LoopGains::", "RtdcGains", "RcGains"]
                .into_iter()
                .filter(|name| text.contains(name))
                .map(|name| {
                    format!(
                        "{f}: names `{name}`, but {DOC} says only `loops` knows the controllers"
                    )
                })
                .collect::<Vec<_>>()
        })
        .collect();
    fail_on(errors);
}

/// The modules a file of `src/` names through `crate::<module>` (in `use` lines and paths, its
/// unit tests and comments aside), as top-level module names.
fn crate_references(text: &str) -> BTreeSet<String> {
    let code = text
        .split("#[cfg(test)]")
        .next()
        .unwrap_or_default()
        .lines()
        .map(|l| l.split("//").next().unwrap_or_default())
        .collect::<Vec<_>>()
        .join("\n");
    let mut out = BTreeSet::new();
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    for (i, _) in code.match_indices("crate::") {
        let rest = &code[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            // `use crate::{a::X, b, c::{..}}`: every first segment of the group.
            let mut depth = 0usize;
            let mut start = true;
            for (j, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => start = true,
                    c if start && !c.is_whitespace() => {
                        start = false;
                        let name = ident(&group[j..]);
                        if name.chars().next().is_some_and(|c| c.is_ascii_lowercase()) {
                            out.insert(name);
                        }
                    }
                    _ => {}
                }
            }
        } else {
            let name = ident(rest);
            // `crate::Type` names an item of the crate root, not a module.
            if name.chars().next().is_some_and(|c| c.is_ascii_lowercase()) {
                out.insert(name);
            }
        }
    }
    out
}

/// The strongly connected components of more than one node (Tarjan's algorithm).
fn circles(graph: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct State<'a> {
        graph: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a str) {
        let n = s.index.len();
        s.index.insert(v, n);
        s.low.insert(v, n);
        s.stack.push(v);
        for w in s.graph.get(v).into_iter().flatten() {
            let w = w.as_str();
            if !s.graph.contains_key(w) {
                continue;
            }
            if !s.index.contains_key(w) {
                visit(s, w);
                let lw = s.low[w];
                let lv = s.low.get_mut(v).expect("visited");
                *lv = (*lv).min(lw);
            } else if s.stack.contains(&w) {
                let iw = s.index[w];
                let lv = s.low.get_mut(v).expect("visited");
                *lv = (*lv).min(iw);
            }
        }
        if s.low[v] == s.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = s.stack.pop() {
                comp.push(w.to_owned());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                s.out.push(comp);
            }
        }
    }
    let mut s = State {
        graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        out: Vec::new(),
    };
    for v in graph.keys() {
        if !s.index.contains_key(v.as_str()) {
            visit(&mut s, v);
        }
    }
    s.out
}

/// The import graph of a crate's top-level modules: a file of `src/a/b.rs` belongs to module
/// `a`; an edge `a -> m` for each `crate::m` it names.
fn module_graph(dir: &str) -> BTreeMap<String, BTreeSet<String>> {
    let src = format!("{dir}/src");
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in rust_files(&src) {
        let rel = &f[src.len() + 1..];
        let top = rel.split('/').next().unwrap_or(rel).trim_end_matches(".rs");
        if top == "lib" || top == "main" {
            continue;
        }
        let refs = crate_references(&read(&f));
        graph
            .entry(top.to_owned())
            .or_default()
            .extend(refs.into_iter().filter(|m| m != top));
    }
    graph
}

#[test]
fn the_module_graph_finds_a_circle() {
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let refs = crate_references(
        "use crate::{b::X, c};\nuse crate::d::{E, F};\nfn f() { crate::Root; } // crate::z\n",
    );
    assert_eq!(
        refs,
        ["b", "c", "d"].map(String::from).into_iter().collect(),
        "references"
    );
    g.insert("a".into(), refs);
    g.insert("b".into(), ["c".to_owned()].into_iter().collect());
    g.insert("c".into(), ["a".to_owned()].into_iter().collect());
    g.insert("d".into(), BTreeSet::new());
    assert_eq!(
        circles(&g),
        vec![vec!["a".to_owned(), "b".to_owned(), "c".to_owned()]]
    );
    g.insert("c".into(), BTreeSet::new());
    assert!(circles(&g).is_empty());
}

#[test]
fn no_crate_has_an_import_circle_between_its_modules() {
    let doc = read(DOC);
    assert!(
        says(&doc, "No crate has an import circle between its modules"),
        "{DOC}: the sentence on import circles this test checks is gone"
    );
    let errors: Vec<String> = members()
        .iter()
        .flat_map(|m| {
            circles(&module_graph(&m.dir))
                .into_iter()
                .map(|c| {
                    format!(
                        "{}: the modules {} import each other in a circle",
                        m.name,
                        c.join(", ")
                    )
                })
                .collect::<Vec<_>>()
        })
        .collect();
    fail_on(errors);
}

//! The layering of ARCHITECTURE.md, checked where the compiler cannot: each crate of
//! `crates/` depends only on the workspace crates its row of the "Crates" table allows (and
//! the core crate on no HTTP, async, database, plotting or network client), inside a crate
//! every `crate::…` path of a module names a module of a lower layer, or of its own layer
//! without a cycle, and every `mod.rs` is a front door (modules, re-exports and docs, no
//! code).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// One crate of the workspace: its folder under `crates/`, the workspace crates it may
/// depend on, and its modules' layers, lowest first.
struct Crate {
    name: &'static str,
    may_depend_on: &'static [&'static str],
    layers: &'static [&'static [&'static str]],
}

/// ARCHITECTURE.md's "Crates" table, lowest first.
const CRATES: &[Crate] = &[
    Crate {
        name: "vlgloc-core",
        may_depend_on: &[],
        layers: &[
            &["error", "geometry", "files", "limits"],
            &["rig", "map", "observation"],
            &["visibility"],
            &["likelihood"],
            &["mcl"],
            &["localizer"],
            &["answer"],
        ],
    },
    Crate {
        name: "vlgloc-perception",
        may_depend_on: &["vlgloc-core"],
        layers: &[&["vlm"]],
    },
    Crate {
        name: "vlgloc-sim",
        may_depend_on: &["vlgloc-core"],
        layers: &[&["sim"], &["dataset"]],
    },
    Crate {
        name: "vlgloc-eval",
        may_depend_on: &["vlgloc-core", "vlgloc-sim"],
        layers: &[&["baselines", "advisor"], &["eval"]],
    },
    Crate {
        name: "vlgloc-server",
        may_depend_on: &[
            "vlgloc-core",
            "vlgloc-perception",
            "vlgloc-sim",
            "vlgloc-eval",
        ],
        layers: &[&["viz"], &["server"]],
    },
    Crate {
        name: "vlgloc-ros2",
        may_depend_on: &["vlgloc-core", "vlgloc-perception", "vlgloc-sim"],
        layers: &[
            &["msg"],
            &["convert"],
            &["tf"],
            &["live", "cameras"],
            &["node"],
        ],
    },
];

/// What the core crate must build without: a user who wants the localizer alone gets none
/// of these.
const NOT_IN_CORE: &[&str] = &[
    "axum", "tokio", "hyper", "rusqlite", "mcap", "plotters", "reqwest", "rerun",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn crate_src(c: &Crate) -> PathBuf {
    root().join("crates").join(c.name).join("src")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The source without comments and string literals (so doc links and messages don't count).
fn code_only(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let b = text.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i] == b'/' && b.get(i + 1) == Some(&b'*') {
            i += 2;
            while i + 1 < b.len() && !(b[i] == b'*' && b[i + 1] == b'/') {
                i += 1;
            }
            i += 2;
        } else if b[i] == b'r' && (b.get(i + 1) == Some(&b'"') || b.get(i + 1) == Some(&b'#')) {
            // raw string r"…" or r#"…"#
            let mut j = i + 1;
            let mut hashes = 0;
            while b.get(j) == Some(&b'#') {
                hashes += 1;
                j += 1;
            }
            if b.get(j) != Some(&b'"') {
                out.push(b[i] as char);
                i += 1;
                continue;
            }
            j += 1;
            let close: Vec<u8> = std::iter::once(b'"')
                .chain(std::iter::repeat_n(b'#', hashes))
                .collect();
            while j < b.len() && !b[j..].starts_with(&close) {
                j += 1;
            }
            i = j + close.len();
            out.push_str("\"\"");
        } else if b[i] == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                if b[i] == b'\\' {
                    i += 1;
                }
                i += 1;
            }
            i += 1;
            out.push_str("\"\"");
        } else if b[i] == b'\'' && b.get(i + 2) == Some(&b'\'') {
            // a char literal such as '"'
            i += 3;
        } else {
            out.push(b[i] as char);
            i += 1;
        }
    }
    out
}

/// The modules named by `crate::a`, `crate::{a, b::c}` paths.
fn crate_references(code: &str) -> BTreeSet<String> {
    let mut refs = BTreeSet::new();
    let mut rest = code;
    while let Some(k) = rest.find("crate::") {
        let before = rest[..k].chars().last();
        rest = &rest[k + "crate::".len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue; // e.g. `vlgloc_crate::`
        }
        if let Some(group) = rest.strip_prefix('{') {
            // Top-level names of a use group: split at depth 0.
            let mut depth = 0;
            let mut item = String::new();
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        refs.insert(first_segment(&item));
                        item.clear();
                        continue;
                    }
                    _ => {}
                }
                if depth == 0 {
                    item.push(c);
                }
            }
            refs.insert(first_segment(&item));
        } else {
            refs.insert(first_segment(rest));
        }
    }
    refs.remove("");
    refs
}

fn first_segment(s: &str) -> String {
    s.trim()
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect()
}

/// The crate-root re-exports and the module each stands for.
fn root_item_module(name: &str) -> Option<&'static str> {
    match name {
        "Error" | "Result" => Some("error"),
        "Pose2" => Some("geometry"),
        _ => None,
    }
}

fn layer_of(c: &Crate, module: &str) -> Option<usize> {
    c.layers.iter().position(|l| l.contains(&module))
}

/// `crates/x/src/a/b.rs` → `a`, `crates/x/src/a.rs` → `a`.
fn top_module(c: &Crate, path: &Path) -> String {
    let rel = path.strip_prefix(crate_src(c)).unwrap();
    let first = rel
        .components()
        .next()
        .unwrap()
        .as_os_str()
        .to_string_lossy();
    first.trim_end_matches(".rs").to_string()
}

/// A crate's module files (not its `lib.rs`).
fn module_files(c: &Crate) -> Vec<PathBuf> {
    let mut files = vec![];
    rust_files(&crate_src(c), &mut files);
    files.retain(|p| top_module(c, p) != "lib");
    files.sort();
    files
}

/// The names under `[dependencies]` of a crate's manifest.
fn dependencies(c: &Crate) -> Vec<String> {
    let manifest =
        std::fs::read_to_string(root().join("crates").join(c.name).join("Cargo.toml")).unwrap();
    let mut in_deps = false;
    let mut deps = vec![];
    for line in manifest.lines().map(str::trim) {
        if line.starts_with('[') {
            in_deps = line == "[dependencies]";
        } else if in_deps && !line.is_empty() && !line.starts_with('#') {
            let name = line.split(['=', '.', ' ']).next().unwrap().trim();
            deps.push(name.to_string());
        }
    }
    deps
}

/// module → (module it imports → files that do).
fn import_graph(c: &Crate) -> BTreeMap<String, BTreeMap<String, BTreeSet<String>>> {
    let mut graph: BTreeMap<String, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    for path in module_files(c) {
        let from = top_module(c, &path);
        let code = code_only(&std::fs::read_to_string(&path).unwrap());
        let entry = graph.entry(from.clone()).or_default();
        for r in crate_references(&code) {
            let to = root_item_module(&r).map(str::to_string).unwrap_or(r);
            if to != from {
                let rel = path
                    .strip_prefix(crate_src(c))
                    .unwrap()
                    .display()
                    .to_string();
                entry.entry(to).or_default().insert(rel);
            }
        }
    }
    graph
}

#[test]
fn every_crate_is_in_the_table() {
    let mut found: Vec<String> = std::fs::read_dir(root().join("crates"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    found.sort();
    let mut listed: Vec<String> = CRATES.iter().map(|c| c.name.to_string()).collect();
    listed.sort();
    assert_eq!(found, listed, "crates/ against ARCHITECTURE.md's table");
}

#[test]
fn crates_depend_only_on_the_crates_below_them() {
    let mut wrong = vec![];
    for c in CRATES {
        for d in dependencies(c) {
            let workspace_crate = d.starts_with("vlgloc");
            if workspace_crate && !c.may_depend_on.contains(&d.as_str()) {
                wrong.push(format!("{} → {d}", c.name));
            }
            if c.name == "vlgloc-core" && NOT_IN_CORE.contains(&d.as_str()) {
                wrong.push(format!("vlgloc-core → {d} (a service dependency)"));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "dependencies the table does not allow:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn every_module_has_a_layer() {
    let mut missing = vec![];
    for c in CRATES {
        for path in module_files(c) {
            let m = top_module(c, &path);
            if layer_of(c, &m).is_none() {
                missing.push(format!("{}: {m}", c.name));
            }
        }
    }
    missing.dedup();
    assert!(
        missing.is_empty(),
        "modules not in ARCHITECTURE.md's layers: {missing:?}"
    );
}

#[test]
fn imports_only_point_down_or_sideways_without_cycles() {
    for c in CRATES {
        let graph = import_graph(c);
        let mut upward = vec![];
        for (from, tos) in &graph {
            let Some(lf) = layer_of(c, from) else {
                continue;
            };
            for (to, files) in tos {
                match layer_of(c, to) {
                    Some(lt) if lt <= lf => {}
                    Some(_) => upward.push(format!("{from} → {to} ({files:?})")),
                    None => upward.push(format!("{from} → unknown module {to} ({files:?})")),
                }
            }
        }
        assert!(
            upward.is_empty(),
            "{}: imports running back up:\n{}",
            c.name,
            upward.join("\n")
        );
        if let Some(cycle) = find_cycle(&graph) {
            panic!("{}: an import cycle: {}", c.name, cycle.join(" → "));
        }
    }
}

/// A cycle among the modules of one layer, by depth-first search for a back edge.
fn find_cycle(graph: &BTreeMap<String, BTreeMap<String, BTreeSet<String>>>) -> Option<Vec<String>> {
    fn visit<'a>(
        m: &'a str,
        graph: &'a BTreeMap<String, BTreeMap<String, BTreeSet<String>>>,
        state: &mut BTreeMap<&'a str, u8>,
        stack: &mut Vec<&'a str>,
    ) -> Option<Vec<String>> {
        state.insert(m, 1);
        stack.push(m);
        for to in graph.get(m).into_iter().flat_map(|t| t.keys()) {
            match state.get(to.as_str()) {
                Some(1) => {
                    let start = stack.iter().position(|s| s == to).unwrap();
                    let mut cycle: Vec<String> =
                        stack[start..].iter().map(|s| s.to_string()).collect();
                    cycle.push(to.clone());
                    return Some(cycle);
                }
                Some(_) => {}
                None => {
                    if let Some(c) = visit(to, graph, state, stack) {
                        return Some(c);
                    }
                }
            }
        }
        stack.pop();
        state.insert(m, 2);
        None
    }
    let mut state = BTreeMap::new();
    for m in graph.keys() {
        if !state.contains_key(m.as_str())
            && let Some(cycle) = visit(m, graph, &mut state, &mut vec![])
        {
            return Some(cycle);
        }
    }
    None
}

#[test]
fn mod_rs_files_are_front_doors() {
    let mut workers = vec![];
    for c in CRATES {
        for path in module_files(c) {
            if path.file_name().unwrap() != "mod.rs" {
                continue;
            }
            let code = code_only(&std::fs::read_to_string(&path).unwrap());
            for line in code.lines().map(str::trim) {
                let ok = line.is_empty()
                    || line.starts_with("pub mod ")
                    || line.starts_with("mod ")
                    || line.starts_with("pub use ")
                    || line.starts_with("pub(crate) use ")
                    || line.starts_with("use ")
                    || line.starts_with("#[cfg")
                    || line.starts_with("#![")
                    // continuation lines of a multi-line `pub use a::{…};`
                    || line.chars().all(|c| c.is_alphanumeric() || "_:{}, ;*".contains(c));
                if !ok {
                    workers.push(format!(
                        "{}: {line}",
                        path.strip_prefix(root()).unwrap().display()
                    ));
                    break;
                }
            }
        }
    }
    assert!(
        workers.is_empty(),
        "mod.rs files holding code (move it to a file of its own):\n{}",
        workers.join("\n")
    );
}

#[test]
fn the_binary_is_thin() {
    let main = std::fs::read_to_string(root().join("src/main.rs")).unwrap();
    assert!(
        main.lines().count() <= 150,
        "src/main.rs has {} lines",
        main.lines().count()
    );
}

#[test]
fn the_checker_sees_imports() {
    let refs = crate_references(&code_only(
        "use crate::{map::{A, B}, Result};\nlet s = \"crate::eval\"; // crate::viz\nuse crate::visibility::X;",
    ));
    assert_eq!(
        refs.into_iter().collect::<Vec<_>>(),
        ["Result", "map", "visibility"]
    );
}

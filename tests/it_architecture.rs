//! The house's layout holds in the code: every crate depends only on what its line of
//! ARCHITECTURE.md allows, and no crate has an import cycle between its modules.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The workspace members: package name → directory.
fn members() -> BTreeMap<String, PathBuf> {
    let text = std::fs::read_to_string(root().join("Cargo.toml")).unwrap();
    let list = text
        .lines()
        .find_map(|l| l.strip_prefix("members = ["))
        .expect("a members line");
    list.trim_end_matches(']')
        .split(',')
        .map(|m| root().join(m.trim().trim_matches('"')))
        .map(|dir| (package_name(&dir), dir))
        .collect()
}

fn package_name(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
    text.lines()
        .find_map(|l| l.strip_prefix("name = "))
        .map(|n| n.trim_matches('"').to_string())
        .unwrap()
}

/// The path dependencies (normal, not dev) of a member, as directories.
fn path_dependencies(dir: &Path) -> Vec<PathBuf> {
    let text = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
    let mut in_deps = false;
    let mut out = Vec::new();
    for line in text.lines() {
        if line.starts_with('[') {
            in_deps = line.trim() == "[dependencies]";
            continue;
        }
        if let (true, Some(i)) = (in_deps, line.find("path = \"")) {
            let rest = &line[i + 8..];
            let p = &rest[..rest.find('"').unwrap()];
            out.push(dir.join(p).canonicalize().unwrap());
        }
    }
    out
}

/// A row of ARCHITECTURE.md's table: layer, the names in the crate cell, the may-depend cell.
struct Row {
    layer: u32,
    names: Vec<String>,
    allowed: String,
}

fn backticked(s: &str) -> Vec<String> {
    s.split('`')
        .skip(1)
        .step_by(2)
        .map(|t| t.trim_end_matches('/').to_string())
        .collect()
}

/// True when `allowed` says "layers A–B" and `layer` is in A..=B.
fn in_layers(allowed: &str, layer: u32) -> bool {
    let Some(rest) = allowed.split("layers ").nth(1) else {
        return false;
    };
    let span: String = rest
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '–')
        .collect();
    let Some((a, b)) = span.split_once('–') else {
        return false;
    };
    let (a, b): (u32, u32) = (a.parse().unwrap(), b.parse().unwrap());
    (a..=b).contains(&layer)
}

fn rows() -> Vec<Row> {
    let text = std::fs::read_to_string(root().join("ARCHITECTURE.md")).unwrap();
    text.lines()
        .filter_map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            let layer = cells.get(1)?.parse().ok()?;
            Some(Row {
                layer,
                names: backticked(cells[2]),
                allowed: cells[4].to_string(),
            })
        })
        .collect()
}

#[test]
fn every_crate_depends_only_on_what_architecture_md_allows() {
    let members = members();
    let rows = rows();
    let dir_of = |name: &str| -> Option<PathBuf> {
        members
            .get(name)
            .cloned()
            .or_else(|| Some(root().join(name)).filter(|d| d.join("Cargo.toml").exists()))
            .map(|d| d.canonicalize().unwrap())
    };
    // every member's row, by directory
    let mut row_of: BTreeMap<PathBuf, &Row> = BTreeMap::new();
    for r in &rows {
        let dirs: Vec<PathBuf> = r.names.iter().filter_map(|n| dir_of(n)).collect();
        assert!(
            !dirs.is_empty(),
            "ARCHITECTURE.md names no crate in {:?}",
            r.names
        );
        row_of.insert(dirs[0].clone(), r);
    }
    let plugins = root().join("plugins").canonicalize().unwrap();
    let abi_crates = ["plugins/abi", "plugins/effect_abi"].map(|a| dir_of(a).unwrap());
    let mut bad = Vec::new();
    for (name, dir) in &members {
        let dir = dir.canonicalize().unwrap();
        let Some(row) = row_of.get(&dir) else {
            if dir.starts_with(&plugins) {
                // an example plugin: it uses its ABI crate only
                for dep in path_dependencies(&dir) {
                    if !abi_crates.contains(&dep) {
                        bad.push(format!(
                            "example plugin {name} depends on {}",
                            dep.display()
                        ));
                    }
                }
            } else {
                bad.push(format!("{name}: no line in ARCHITECTURE.md"));
            }
            continue;
        };
        for dep in path_dependencies(&dir) {
            let Some(drow) = row_of.get(&dep) else {
                bad.push(format!(
                    "{name} depends on {}, which has no line",
                    dep.display()
                ));
                continue;
            };
            let named = drow
                .names
                .iter()
                .any(|n| row.allowed.contains(&format!("`{n}`")));
            let ok = named || row.allowed == "everything" || in_layers(&row.allowed, drow.layer);
            if !ok {
                bad.push(format!(
                    "{name} (layer {}) depends on {:?} (layer {}), not allowed by \"{}\"",
                    row.layer, drow.names, drow.layer, row.allowed
                ));
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// The modules of a crate's `src/` and the modules each one names (`crate::…`, `super::…`
/// outside comments and `#[cfg(test)] mod tests`), a child's reference to its parent left out.
fn module_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    walk(src, &mut files);
    let module = |p: &Path| {
        let rel = p.strip_prefix(src).unwrap().with_extension("");
        let mut parts: Vec<String> = rel.iter().map(|c| c.to_string_lossy().into()).collect();
        if matches!(
            parts.last().map(String::as_str),
            Some("mod" | "lib" | "main")
        ) {
            parts.pop();
        }
        parts.join("::")
    };
    let names: BTreeSet<String> = files.iter().map(|f| module(f)).collect();
    let mut graph = BTreeMap::new();
    for f in &files {
        let m = module(f);
        let text = std::fs::read_to_string(f).unwrap();
        let code = text.split("#[cfg(test)]\nmod tests").next().unwrap();
        let mut deps = BTreeSet::new();
        for line in code.lines().filter(|l| !l.trim_start().starts_with("//")) {
            for (prefix, base) in [("crate::", String::new()), ("super::", parent(&m))] {
                for (i, _) in line.match_indices(prefix) {
                    let path: String = line[i + prefix.len()..]
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                        .collect();
                    let parts: Vec<&str> = path.split("::").collect();
                    for k in (1..=parts.len()).rev() {
                        let rel = parts[..k].join("::");
                        let full = if base.is_empty() {
                            rel
                        } else {
                            format!("{base}::{rel}")
                        };
                        if names.contains(&full) {
                            deps.insert(full);
                            break;
                        }
                    }
                }
            }
        }
        deps.retain(|d| *d != m && !m.starts_with(&format!("{d}::")) && !d.is_empty());
        graph.insert(m, deps);
    }
    graph
}

fn parent(m: &str) -> String {
    m.rsplit_once("::")
        .map_or(String::new(), |(p, _)| p.to_string())
}

/// A cycle of the graph, if it has one (depth-first search).
fn cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        v: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(v.to_string(), 1);
        stack.push(v.to_string());
        for w in g.get(v).into_iter().flatten() {
            match state.get(w.as_str()).copied().unwrap_or(0) {
                1 => {
                    let i = stack.iter().position(|s| s == w).unwrap();
                    return Some(stack[i..].to_vec());
                }
                0 => {
                    if let Some(c) = visit(w, g, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(v.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for v in graph.keys() {
        if !state.contains_key(v.as_str())
            && let Some(c) = visit(v, graph, &mut state, &mut Vec::new())
        {
            return Some(c);
        }
    }
    None
}

#[test]
fn no_crate_has_an_import_cycle_between_its_modules() {
    let mut bad = Vec::new();
    for (name, dir) in members() {
        let src = dir.join("src");
        if !src.is_dir() {
            continue;
        }
        if let Some(c) = cycle(&module_graph(&src)) {
            bad.push(format!("{name}: {}", c.join(" → ")));
        }
    }
    assert!(bad.is_empty(), "import cycles:\n{}", bad.join("\n"));
}

/// The cycle finder finds a cycle it is shown, so the test above can fail.
#[test]
fn the_cycle_finder_finds_a_cycle() {
    let g: BTreeMap<String, BTreeSet<String>> = [
        ("a", vec!["b"]),
        ("b", vec!["c"]),
        ("c", vec!["a"]),
        ("d", vec!["a"]),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v.into_iter().map(String::from).collect()))
    .collect();
    let c = cycle(&g).unwrap();
    assert_eq!(c.len(), 3, "{c:?}");
    let mut acyclic = g.clone();
    acyclic.get_mut("c").unwrap().clear();
    assert_eq!(cycle(&acyclic), None);
}

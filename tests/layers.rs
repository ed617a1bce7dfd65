//! The library's import graph reads in one direction (docs/architecture.md 2): commands on top,
//! then the composition root, the config, the loop, and the stages below it, with the model at
//! the bottom. This test reads every `crate::` path in `src/` and fails on an import that goes
//! up or sideways, and on any cycle, naming the file and the line.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Layers, bottom first: a module may use modules of lower layers only.
const LAYERS: &[&[&str]] = &[
    &["contact"],
    &["model"],
    &["plant"],
    &["environment"],
    &["record"],
    &["metrics", "drive"],
    &["sim"],
    &["episode"],
    &["config"],
    &["assemble"],
    &["model_form_study"],
    &["experiment", "validate", "bench", "variants", "wake_study"],
    &["sweep"],
];

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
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

/// The top-level module a file belongs to (`src/plant/rapier.rs` → `plant`).
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).ok()?;
    let first = rel.components().next()?.as_os_str().to_str()?;
    match first {
        "lib.rs" | "main.rs" => None,
        f => Some(f.trim_end_matches(".rs").to_string()),
    }
}

/// `(line, module)` for every `crate::module` path outside comments, including the names inside
/// `use crate::{a, b::c}` groups.
fn crate_refs(text: &str) -> Vec<(usize, String)> {
    // Comments out, lines kept, so a `use crate::{...}` group may span lines.
    let code: String = text
        .lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n");
    let line_at = |pos: usize| code[..pos].matches('\n').count() + 1;
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let mut refs = Vec::new();
    for (at, _) in code.match_indices("crate::") {
        let after = &code[at + "crate::".len()..];
        let line = line_at(at);
        let Some(group) = after.strip_prefix('{') else {
            let name = ident(after);
            if !name.is_empty() {
                refs.push((line, name));
            }
            continue;
        };
        // The first name of each top-level item of the group: `{a::{x, y}, b}` → a, b.
        let (mut depth, mut expect) = (0usize, true);
        let mut name = String::new();
        for ch in group.chars() {
            match ch {
                '{' => depth += 1,
                '}' if depth == 0 => break,
                '}' => depth -= 1,
                ',' if depth == 0 => expect = true,
                c if expect && (c.is_alphanumeric() || c == '_') => name.push(c),
                _ if expect && !name.is_empty() => {
                    refs.push((line, std::mem::take(&mut name)));
                    expect = false;
                }
                _ => {}
            }
        }
        if !name.is_empty() {
            refs.push((line, name));
        }
    }
    refs
}

#[test]
fn imports_follow_the_data_path_and_have_no_cycle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut graph: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    let mut wrong = Vec::new();
    for f in &files {
        let Some(from) = module_of(&src, f) else {
            continue;
        };
        let Some(lf) = layer_of(&from) else {
            wrong.push(format!("{}: module `{from}` has no layer", f.display()));
            continue;
        };
        let text = std::fs::read_to_string(f).unwrap();
        for (line, to) in crate_refs(&text) {
            if to == from {
                continue;
            }
            let at = format!("{}:{line}", f.strip_prefix(&src).unwrap().display());
            match layer_of(&to) {
                None => wrong.push(format!("{at}: `crate::{to}` is not a module of the layers")),
                Some(lt) if lt >= lf => wrong.push(format!(
                    "{at}: `{from}` (layer {lf}) uses `{to}` (layer {lt}): imports go down only"
                )),
                Some(_) => {}
            }
            graph
                .entry(from.clone())
                .or_default()
                .entry(to)
                .or_insert(at);
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    // Strictly descending layers cannot form a cycle; check it anyway, independently of the
    // table, so a future edit of LAYERS cannot hide one.
    fn visit(
        n: &str,
        g: &BTreeMap<String, BTreeMap<String, String>>,
        stack: &mut Vec<String>,
        done: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = stack.iter().position(|s| s == n) {
            return Some(stack[i..].to_vec());
        }
        if done.iter().any(|d| d == n) {
            return None;
        }
        stack.push(n.to_string());
        for m in g
            .get(n)
            .map(|e| e.keys().collect::<Vec<_>>())
            .unwrap_or_default()
        {
            if let Some(c) = visit(m, g, stack, done) {
                return Some(c);
            }
        }
        stack.pop();
        done.push(n.to_string());
        None
    }
    let mut done = Vec::new();
    for n in graph.keys() {
        let cycle = visit(n, &graph, &mut Vec::new(), &mut done);
        assert!(cycle.is_none(), "import cycle: {:?}", cycle);
    }
}

#[test]
fn the_library_does_not_use_the_command_line_crates() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    for f in files.iter().filter(|f| !f.ends_with("main.rs")) {
        let text = std::fs::read_to_string(f).unwrap();
        for (i, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            assert!(
                !code.contains("clap") && !code.contains("indicatif"),
                "{}:{}: the library must not depend on the CLI crates",
                f.display(),
                i + 1
            );
        }
    }
}

#[test]
fn the_detector_sees_grouped_and_inline_paths() {
    let refs = crate_refs(
        "use crate::{model::{State, Params},\n    plant};\nlet x = crate::sim::run(); // crate::no\n",
    );
    let names: Vec<&str> = refs.iter().map(|r| r.1.as_str()).collect();
    assert_eq!(names, ["model", "plant", "sim"]);
}

//! The layout rules of `src/` (issue 14), checked on the sources: no file
//! over 800 lines, no function over 120 lines, and no import circle between
//! files. Parent and child modules may use each other (a `mod.rs` re-exports
//! its children, children use its shared types); every other pair of files
//! must not reach each other through `crate::…`, `super::…` or `self::…`
//! paths.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const MAX_FILE_LINES: usize = 800;
const MAX_FN_LINES: usize = 120;

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .expect("readable dir")
        .map(|e| e.expect("entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// `src/a/b/mod.rs` → `a::b`, `src/a/c.rs` → `a::c`.
fn module_of(path: &Path) -> String {
    let rel = path.strip_prefix("src").expect("under src");
    let mut parts: Vec<String> = rel
        .iter()
        .map(|s| s.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts.join("::")
}

/// The code without comments and string literals (so paths in docs and
/// messages do not count).
fn code_only(src: &str) -> String {
    let mut out = String::with_capacity(src.len());
    let b = src.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'/' && i + 1 < b.len() && b[i + 1] == b'/' {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i] == b'/' && i + 1 < b.len() && b[i + 1] == b'*' {
            i += 2;
            while i + 1 < b.len() && !(b[i] == b'*' && b[i + 1] == b'/') {
                i += 1;
            }
            i += 2;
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
        } else if b[i] == b'\'' && i + 2 < b.len() && (b[i + 2] == b'\'' || b[i + 1] == b'\\') {
            // a char literal
            i += 1;
            while i < b.len() && b[i] != b'\'' {
                if b[i] == b'\\' {
                    i += 1;
                }
                i += 1;
            }
            i += 1;
        } else {
            out.push(b[i] as char);
            i += 1;
        }
    }
    out
}

/// Every path that starts with `crate`, `super` or `self`, with `use` groups
/// (`use a::{b, c::d}`) expanded one level.
fn paths(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    let words: Vec<char> = code.chars().collect();
    let mut i = 0;
    let is_id = |c: char| c.is_alphanumeric() || c == '_';
    while i < words.len() {
        let start_ok = i == 0 || !is_id(words[i - 1]) && words[i - 1] != ':';
        let rest: String = words[i..(i + 7).min(words.len())].iter().collect();
        if start_ok
            && (rest.starts_with("crate::")
                || rest.starts_with("super::")
                || rest.starts_with("self::"))
        {
            let mut j = i;
            while j < words.len() && (is_id(words[j]) || words[j] == ':') {
                j += 1;
            }
            let base: String = words[i..j].iter().collect();
            let base = base.trim_end_matches(':').to_string();
            if j < words.len() && words[j] == '{' && base.len() < j - i {
                // a group: `base::{x, y::z, …}`
                let mut depth = 0;
                let mut k = j;
                let mut item = String::new();
                let mut items = Vec::new();
                while k < words.len() {
                    let c = words[k];
                    match c {
                        '{' => depth += 1,
                        '}' => {
                            depth -= 1;
                            if depth == 0 {
                                items.push(std::mem::take(&mut item));
                                break;
                            }
                        }
                        ',' if depth == 1 => items.push(std::mem::take(&mut item)),
                        _ if depth >= 1 => item.push(c),
                        _ => {}
                    }
                    k += 1;
                }
                for it in items {
                    let it = it.split(" as ").next().unwrap_or("").trim();
                    let it = it.split("::{").next().unwrap_or("").trim();
                    if !it.is_empty() {
                        out.push(format!("{base}::{it}"));
                    }
                }
                out.push(base);
                i = k;
            } else {
                out.push(base);
                i = j;
            }
        } else {
            i += 1;
        }
    }
    out
}

/// The module (file) a path points into, from module `cur`.
fn resolve(cur: &str, path: &str, mods: &BTreeSet<String>) -> Option<String> {
    let mut segs: Vec<&str> = path.split("::").filter(|s| !s.is_empty()).collect();
    let mut base: Vec<&str> = Vec::new();
    match segs.first() {
        Some(&"crate") => {
            segs.remove(0);
        }
        Some(&"super") => {
            base = cur.split("::").collect();
            while segs.first() == Some(&"super") {
                base.pop();
                segs.remove(0);
            }
        }
        Some(&"self") => {
            base = cur.split("::").collect();
            segs.remove(0);
        }
        _ => return None,
    }
    for n in (0..=segs.len()).rev() {
        let m: Vec<&str> = base
            .iter()
            .copied()
            .chain(segs[..n].iter().copied())
            .collect();
        let m = m.join("::");
        if mods.contains(&m) {
            return Some(m);
        }
    }
    None
}

fn is_ancestor(a: &str, b: &str) -> bool {
    a.is_empty() || b.starts_with(&format!("{a}::"))
}

/// Strongly connected components with more than one file (Tarjan).
fn cycles(edges: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct T<'a> {
        edges: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<String, usize>,
        low: BTreeMap<String, usize>,
        stack: Vec<String>,
        on: BTreeSet<String>,
        next: usize,
        out: Vec<Vec<String>>,
    }
    fn visit(t: &mut T<'_>, v: &str) {
        t.index.insert(v.into(), t.next);
        t.low.insert(v.into(), t.next);
        t.next += 1;
        t.stack.push(v.into());
        t.on.insert(v.into());
        let succ: Vec<String> = t
            .edges
            .get(v)
            .map(|s| s.iter().cloned().collect())
            .unwrap_or_default();
        for w in succ {
            if !t.index.contains_key(&w) {
                visit(t, &w);
                let lw = t.low[&w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if t.on.contains(&w) {
                let iw = t.index[&w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = Vec::new();
            loop {
                let w = t.stack.pop().unwrap();
                t.on.remove(&w);
                let done = w == v;
                comp.push(w);
                if done {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                t.out.push(comp);
            }
        }
    }
    let mut t = T {
        edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        next: 0,
        out: Vec::new(),
    };
    let nodes: Vec<String> = edges.keys().cloned().collect();
    for v in nodes {
        if !t.index.contains_key(&v) {
            visit(&mut t, &v);
        }
    }
    t.out
}

/// Source files of the library (not `main.rs`, `lib.rs` or test modules).
fn library_files() -> Vec<(String, String)> {
    let mut files = Vec::new();
    rust_files(Path::new("src"), &mut files);
    files
        .iter()
        .filter(|p| {
            let m = module_of(p);
            m != "lib"
                && m != "main"
                && !m.starts_with("cli")
                && !m.split("::").any(|s| s == "tests")
        })
        .map(|p| (module_of(p), std::fs::read_to_string(p).expect("readable")))
        .collect()
}

#[test]
fn no_import_circle_between_files() {
    let files = library_files();
    let mods: BTreeSet<String> = files.iter().map(|(m, _)| m.clone()).collect();
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (m, src) in &files {
        let code = code_only(src);
        let set = edges.entry(m.clone()).or_default();
        for p in paths(&code) {
            if let Some(t) = resolve(m, &p, &mods)
                && t != *m
                && !is_ancestor(m, &t)
                && !is_ancestor(&t, m)
            {
                set.insert(t);
            }
        }
    }
    // The checker sees the circle the issue named, had it come back.
    assert!(
        resolve(
            "estimation::smoother::graph",
            "super::solver::levenberg_marquardt",
            &mods
        )
        .is_some()
    );
    let found = cycles(&edges);
    assert!(found.is_empty(), "import circles between files: {found:?}");
    // And the circle finder finds one.
    let mut toy: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    toy.entry("a".into()).or_default().insert("b".into());
    toy.entry("b".into()).or_default().insert("c".into());
    toy.entry("c".into()).or_default().insert("a".into());
    toy.entry("d".into()).or_default().insert("a".into());
    assert_eq!(
        cycles(&toy),
        vec![vec!["a".to_string(), "b".into(), "c".into()]]
    );
}

fn check_sizes(dir: &str) {
    let mut files = Vec::new();
    rust_files(Path::new(dir), &mut files);
    assert!(!files.is_empty());
    let mut too_long = Vec::new();
    for p in &files {
        let text = std::fs::read_to_string(p).expect("readable");
        let n = text.lines().count();
        if n > MAX_FILE_LINES {
            too_long.push(format!("{} ({n} lines)", p.display()));
        }
    }
    assert!(
        too_long.is_empty(),
        "files over {MAX_FILE_LINES} lines: {too_long:?}"
    );
}

#[test]
fn no_file_over_800_lines() {
    check_sizes("src");
    check_sizes("tests");
}

/// Length of every `fn` item: from its line to the line of its closing
/// brace (brace depth counted on the code without comments and strings).
fn function_lengths(src: &str) -> Vec<(String, usize)> {
    let code = code_only(src);
    let lines: Vec<&str> = code.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let t = line.trim_start();
        let t = t
            .trim_start_matches("pub(crate) ")
            .trim_start_matches("pub(super) ")
            .trim_start_matches("pub ")
            .trim_start_matches("const ")
            .trim_start_matches("unsafe ");
        let Some(rest) = t.strip_prefix("fn ") else {
            continue;
        };
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        let (mut depth, mut opened) = (0i64, false);
        for (j, l) in lines.iter().enumerate().skip(i) {
            for c in l.chars() {
                match c {
                    '{' => {
                        depth += 1;
                        opened = true;
                    }
                    '}' => depth -= 1,
                    ';' if !opened && depth == 0 => break,
                    _ => {}
                }
            }
            if opened && depth <= 0 {
                out.push((name.clone(), j - i + 1));
                break;
            }
            if !opened && l.trim_end().ends_with(';') {
                break;
            }
        }
    }
    out
}

#[test]
fn no_function_over_120_lines() {
    let mut files = Vec::new();
    rust_files(Path::new("src"), &mut files);
    let mut long = Vec::new();
    for p in &files {
        let text = std::fs::read_to_string(p).expect("readable");
        for (name, n) in function_lengths(&text) {
            if n > MAX_FN_LINES {
                long.push(format!("{}: {name} ({n} lines)", p.display()));
            }
        }
    }
    assert!(
        long.is_empty(),
        "functions over {MAX_FN_LINES} lines: {long:?}"
    );
    // The counter counts: a known function of this file has its length.
    let me = function_lengths(include_str!("layout.rs"));
    assert!(me.iter().any(|(n, l)| n == "function_lengths" && *l > 30));
}

//! The README says what the program does (issue 16, "README truth"): the
//! main job prints exactly the block the README shows (but the wall time),
//! and every command example and usage line uses flags the subcommand has
//! and files the repository has.

#[path = "common/cli.rs"]
mod cli;

use std::collections::BTreeMap;

use cli::{kresling, ok};

fn readme() -> String {
    std::fs::read_to_string("README.md").expect("README.md")
}

/// The lines of the README's code blocks, continuation lines (`\`) joined,
/// and a synopsis line's indented continuation (starting with `[`) joined.
fn code_lines(text: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut inside = false;
    let mut joining = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            inside = !inside;
            joining = false;
            continue;
        }
        if !inside {
            continue;
        }
        let t = line.trim();
        if (joining || t.starts_with('[')) && !out.is_empty() {
            let last = out.last_mut().unwrap();
            last.push(' ');
            last.push_str(t.trim_end_matches('\\').trim());
        } else {
            out.push(t.trim_end_matches('\\').trim().to_string());
        }
        joining = t.ends_with('\\');
    }
    out
}

/// The kresling commands among the code lines: (subcommand, arguments).
fn commands(lines: &[String]) -> Vec<(String, Vec<String>)> {
    lines
        .iter()
        .filter_map(|l| {
            let rest = l
                .strip_prefix("cargo run --release -- ")
                .or_else(|| l.strip_prefix("kresling "))?;
            let rest = rest.split(" #").next().unwrap_or(rest);
            let mut words = rest.split_whitespace().map(String::from);
            let sub = words.next()?;
            Some((sub, words.collect()))
        })
        .collect()
}

#[test]
fn the_main_job_prints_what_the_readme_shows() {
    let text = readme();
    let start = text
        .find("What the main job prints")
        .expect("the main job's output block");
    let block: Vec<&str> = text[start..]
        .split("```")
        .nth(1)
        .expect("a code block")
        .lines()
        .filter(|l| !l.trim().is_empty())
        .collect();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("climb-straight");
    let printed = ok(&[
        "run",
        "scenes/climb-straight.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    let normalise = |l: &str| {
        let l = l.replace(out.to_str().unwrap(), "out/climb-straight");
        match l.find("wall time ") {
            Some(i) => format!("{}wall time <t> s", &l[..i]),
            None => l,
        }
    };
    let got: Vec<String> = printed
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(normalise)
        .collect();
    let want: Vec<String> = block.iter().map(|l| normalise(l)).collect();
    assert_eq!(got, want, "README block vs what `run` printed");
}

#[test]
fn readme_commands_use_real_flags_and_files() {
    let text = readme();
    let cmds = commands(&code_lines(&text));
    assert!(cmds.len() >= 12, "found only {} commands", cmds.len());
    let mut helps: BTreeMap<String, String> = BTreeMap::new();
    for (sub, args) in &cmds {
        let help = helps.entry(sub.clone()).or_insert_with(|| {
            let (code, out, err) = kresling(&[sub, "--help"]);
            assert_eq!(code, 0, "`kresling {sub} --help` failed: {err}");
            out
        });
        for a in args {
            let a = a.trim_matches(|c| c == '[' || c == ']' || c == '.');
            if let Some(flag) = a.strip_prefix("--") {
                let flag = flag.split(['=', ' ']).next().unwrap();
                assert!(
                    help.contains(&format!("--{flag}")),
                    "README: `kresling {sub} … --{flag}`: no such flag in `kresling {sub} --help`"
                );
            } else if (a.starts_with("scenes/")
                || a.starts_with("models/")
                || a.starts_with("docs/"))
                && !a.contains('*')
            {
                assert!(
                    std::path::Path::new(a).exists(),
                    "README: `kresling {sub} … {a}`: no such file"
                );
            }
        }
    }
    // the runnable examples (no placeholders) also run: a bad flag value or
    // an unknown --vary field would exit 2. Sweeps run one seed of their
    // first value (the dynamic friction sweep's first, μ = 0.05, falls
    // within a second)
    for (sub, args) in &cmds {
        if args.iter().any(|a| {
            a.contains('[') || a.chars().any(|c| c.is_ascii_uppercase()) || a.contains("...")
        }) {
            continue; // a synopsis line
        }
        if sub == "sweep" {
            let tmp = tempfile::tempdir().unwrap();
            let mut a: Vec<String> = vec![sub.clone()];
            let mut it = args.iter();
            while let Some(x) = it.next() {
                if x == "--seeds" {
                    it.next();
                    a.extend(["--seeds".into(), "1".into()]);
                } else if let Some(v) = x.strip_prefix("--vary") {
                    // keep the field, one value: it must exist in the scene
                    let spec = if v.is_empty() {
                        it.next().unwrap().clone()
                    } else {
                        v.to_string()
                    };
                    let field = spec.split('=').next().unwrap().to_string();
                    let first = spec
                        .split('=')
                        .nth(1)
                        .unwrap()
                        .split("..")
                        .next()
                        .unwrap()
                        .split(',')
                        .next()
                        .unwrap()
                        .to_string();
                    a.extend(["--vary".into(), format!("{field}={first}")]);
                } else {
                    a.push(x.clone());
                }
            }
            a.extend([
                "--no-plots".into(),
                "--quiet".into(),
                "--out".into(),
                tmp.path().join("s").to_str().unwrap().into(),
            ]);
            let refs: Vec<&str> = a.iter().map(String::as_str).collect();
            let (code, out, err) = kresling(&refs);
            assert_eq!(code, 0, "README: kresling {refs:?}: {err}");
            assert!(
                out.contains("1 of 1 runs finished: 1 ok"),
                "README: kresling {refs:?}: {out}"
            );
        } else if sub == "fk" {
            let refs: Vec<&str> = std::iter::once(sub.as_str())
                .chain(args.iter().map(String::as_str))
                .collect();
            ok(&refs);
        }
    }
}

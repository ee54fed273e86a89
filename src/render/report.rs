//! Image 10: `report.html`: the scene, the summary tables and every image,
//! embedded as base64 data URIs, with inline CSS: one file, readable
//! offline with no external assets.

use std::fmt::Write as _;

use base64::Engine as _;

use super::data::RunData;

/// An image of the report: file name, caption and encoded bytes.
pub struct Item<'a> {
    /// File name (`shape.png`).
    pub file: &'a str,
    /// Caption.
    pub caption: String,
    /// Encoded PNG or GIF.
    pub bytes: &'a [u8],
}

/// Escape text for HTML.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            c => o.push(c),
        }
    }
    o
}

const CSS: &str = "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}\
h1{font-size:1.6em}h2{font-size:1.25em;margin-top:2em;border-bottom:1px solid #ccc}\
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:.25em .6em;text-align:left}\
th{background:#f1f3f6}td.n{text-align:right;font-family:monospace}figure{margin:1.5em 0}\
img{max-width:100%;border:1px solid #ddd}figcaption{color:#555;font-size:.9em}\
pre{background:#f6f7f9;padding:.8em;overflow:auto;font-size:.85em}";

fn value(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Number(n) => match n.as_f64() {
            Some(x) if n.is_f64() => format!("{x:.6}"),
            _ => n.to_string(),
        },
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Array(a) => a.iter().map(value).collect::<Vec<_>>().join(", "),
        other => other.to_string(),
    }
}

/// A length in metres as millimetres to `d` decimals, with no sign on a
/// value that rounds to zero.
fn mm(x: f64, d: usize) -> String {
    let v = format!("{:.d$}", x * 1e3);
    let v = if v
        .trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        v.trim_start_matches('-').to_string()
    } else {
        v
    };
    format!("{v} mm")
}

/// The headline of a run's summary, first: the climb's outcome and
/// progress, contacts and penetration (and, for the dynamic model, its
/// fall and forces), with
/// units and a precision that suits each figure.
fn headline(out: &mut String, v: &serde_json::Value) {
    let f = |k: &str| v.get(k).and_then(serde_json::Value::as_f64);
    let mut rows: Vec<(&str, String)> = Vec::new();
    if let Some(fell) = v.get("fell").and_then(serde_json::Value::as_bool) {
        let outcome = match (
            fell,
            v.get("fall_sample").and_then(serde_json::Value::as_u64),
        ) {
            (true, Some(i)) => format!("fell at sample {i}"),
            (true, None) => "fell".into(),
            (false, _) => "held (no fall)".into(),
        };
        rows.push(("outcome (dynamic model)", outcome));
    }
    let o = v.get("outcome");
    let of = |k: &str| o.and_then(|o| o.get(k)).and_then(serde_json::Value::as_f64);
    if let Some(status) = o
        .and_then(|o| o.get("status"))
        .and_then(serde_json::Value::as_str)
    {
        let success = o
            .and_then(|o| o.get("success"))
            .and_then(serde_json::Value::as_bool)
            .unwrap_or(false);
        let need = match (of("success_fraction"), of("reference_progress")) {
            (Some(fr), Some(r)) => format!(" (needs {fr} × {})", mm(r, 1)),
            _ => String::new(),
        };
        rows.push((
            "outcome",
            format!(
                "{status}, {}{need}",
                if success { "success" } else { "no success" }
            ),
        ));
    }
    if let Some(x) = of("progress").or_else(|| f("progress")) {
        rows.push(("progress along the centreline (bottom disk)", mm(x, 1)));
    }
    if let Some(x) = of("progress_per_cycle") {
        rows.push(("progress per cycle", mm(x, 2)));
    }
    if let Some(n) = o
        .and_then(|o| o.get("stalled_cycles"))
        .and_then(serde_json::Value::as_u64)
    {
        rows.push(("stalled cycles", n.to_string()));
    }
    if let Some(x) = f("climbed") {
        rows.push(("climbed (bottom disk, along the pipe's axis)", mm(x, 1)));
    }
    if let Some(x) = f("efficiency") {
        rows.push(("efficiency (vs a non-slipping inchworm)", format!("{x:.2}")));
    }
    for (k, label) in [
        ("cycles", "cycles"),
        ("switches", "anchor switches"),
        ("wall_contacts", "wall contacts started"),
    ] {
        if let Some(n) = v.get(k).and_then(serde_json::Value::as_u64) {
            rows.push((label, n.to_string()));
        }
    }
    match f("min_clearance") {
        Some(x) => rows.push(("smallest clearance", mm(x, 3))),
        None => rows.push(("smallest clearance", "no wall (free space)".into())),
    }
    if let Some(x) = f("max_penetration") {
        rows.push(("deepest penetration", mm(x, 3)));
    }
    if let Some(x) = f("max_normal_force") {
        rows.push(("largest wall normal force (one body)", format!("{x:.2} N")));
    }
    if let Some(x) = f("total_slip") {
        rows.push(("total slip of the anchored disks", mm(x, 1)));
    }
    out.push_str("<table class=headline>");
    for (k, x) in rows {
        let _ = write!(
            out,
            "<tr><td>{}</td><td class=n>{}</td></tr>",
            esc(k),
            esc(&x)
        );
    }
    out.push_str("</table>");
}

/// A two-column table of a JSON object's fields.
pub fn json_table(out: &mut String, v: &serde_json::Value) {
    out.push_str("<table><tr><th>field</th><th>value</th></tr>");
    if let Some(o) = v.as_object() {
        for (k, x) in o {
            if x.is_object() {
                continue;
            }
            let _ = write!(
                out,
                "<tr><td>{}</td><td class=n>{}</td></tr>",
                esc(k),
                esc(&value(x))
            );
        }
    }
    out.push_str("</table>");
}

/// Images as figures.
pub fn figures(out: &mut String, items: &[Item<'_>]) {
    for it in items {
        let mime = if it.file.ends_with(".gif") {
            "image/gif"
        } else {
            "image/png"
        };
        let b64 = base64::engine::general_purpose::STANDARD.encode(it.bytes);
        let _ = write!(
            out,
            "<figure><img alt=\"{f}\" src=\"data:{mime};base64,{b64}\"><figcaption><b>{f}</b>: {c}</figcaption></figure>",
            f = esc(it.file),
            c = esc(&it.caption)
        );
    }
}

/// The header of a report page.
pub fn head(title: &str) -> String {
    format!(
        "<!DOCTYPE html><html lang=en><head><meta charset=utf-8><title>{}</title><style>{CSS}</style></head><body>",
        esc(title)
    )
}

/// The report of one run.
pub fn run_report(data: &RunData, items: &[Item<'_>]) -> String {
    let s = &data.scene;
    let mut o = head(&format!("kresling run: {}", s.name));
    let _ = write!(
        o,
        "<h1>kresling run: {}</h1><p>{}</p>",
        esc(&s.name),
        esc(&s.description)
    );
    o.push_str("<h2>Summary</h2>");
    headline(&mut o, &data.summary);
    o.push_str("<h3>Every summary field</h3>");
    json_table(&mut o, &data.summary);
    o.push_str("<h2>Robot</h2><table><tr><th>section</th><th>tendon radius (m)</th><th>link length (m)</th><th>body radius (m)</th><th>tendon range (m)</th><th>links</th></tr>");
    for (k, sec) in s.model.sections.iter().enumerate() {
        let _ = write!(
            o,
            "<tr><td>{}</td><td class=n>{}</td><td class=n>{}</td><td class=n>{}</td><td class=n>{} – {}</td><td class=n>{}</td></tr>",
            k + 1,
            sec.tendon_radius,
            sec.link_length,
            sec.body_radius,
            sec.tendon_range[0],
            sec.tendon_range[1],
            sec.links
        );
    }
    o.push_str("</table>");
    o.push_str("<h2>Scene</h2><table>");
    let pipe = s
        .pipe
        .as_ref()
        .map_or("none (free space)".to_string(), |p| {
            format!("{}, inner radius {} m", p.kind, p.radius)
        });
    for (k, v) in [
        ("pipe", pipe),
        ("gait profile", s.gait.profile.name().to_string()),
        ("cycles (repeats expanded)", s.gait.cycles.len().to_string()),
        ("sample period (s)", s.gait.sample_period.to_string()),
        ("contact model", s.contact.model.name().to_string()),
        (
            "bodies that may halt a cycle",
            s.contact.rule.bodies.name().to_string(),
        ),
        ("seed", s.seed.to_string()),
    ] {
        let _ = write!(o, "<tr><td>{}</td><td>{}</td></tr>", esc(k), esc(&v));
    }
    o.push_str("</table>");
    if let Some(est) = &data.estimates {
        o.push_str("<h2>Estimation RMSE</h2><table><tr><th>estimator</th><th>position RMSE (m)</th><th>rotation RMSE (deg)</th></tr>");
        for (n, p, r) in super::charts::rmse(est) {
            let _ = write!(
                o,
                "<tr><td>{}</td><td class=n>{p:.6}</td><td class=n>{r:.4}</td></tr>",
                esc(&n)
            );
        }
        o.push_str("</table>");
    }
    o.push_str("<h2>Images</h2>");
    figures(&mut o, items);
    let _ = writeln!(
        o,
        "<h2>Scene file as run</h2><pre>{}</pre></body></html>",
        esc(&data.scene_text)
    );
    o
}

/// The report of a `compare` folder.
pub fn compare_report(name: &str, comparison: &serde_json::Value, items: &[Item<'_>]) -> String {
    let mut o = head(&format!("kresling compare: {name}"));
    let _ = write!(o, "<h1>kresling compare: {}</h1>", esc(name));
    o.push_str("<p>Full reports of each model: <a href=\"analytic/report.html\">analytic</a>, <a href=\"physics/report.html\">physics</a>.</p>");
    o.push_str("<h2>Comparison</h2>");
    json_table(&mut o, comparison);
    o.push_str("<h2>Summaries</h2><table><tr><th>field</th><th>analytic</th><th>physics</th></tr>");
    if let (Some(a), Some(p)) = (
        comparison["analytic"].as_object(),
        comparison["physics"].as_object(),
    ) {
        for (k, x) in a {
            let y = p.get(k).map(value).unwrap_or_default();
            let _ = write!(
                o,
                "<tr><td>{}</td><td class=n>{}</td><td class=n>{}</td></tr>",
                esc(k),
                esc(&value(x)),
                esc(&y)
            );
        }
    }
    o.push_str("</table>");
    if let Some(sw) = comparison["switch_samples"].as_array() {
        o.push_str("<h2>Switch samples</h2><table><tr><th>cycle</th><th>analytic</th><th>physics</th></tr>");
        for s in sw {
            let f = |v: &serde_json::Value| v.as_u64().map_or("-".into(), |x| x.to_string());
            let _ = write!(
                o,
                "<tr><td>{}</td><td class=n>{}</td><td class=n>{}</td></tr>",
                f(&s["cycle"]),
                f(&s["analytic"]),
                f(&s["physics"])
            );
        }
        o.push_str("</table>");
    }
    o.push_str("<h2>Images</h2>");
    figures(&mut o, items);
    o.push_str("</body></html>\n");
    o
}

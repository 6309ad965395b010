//! A small Markdown-to-HTML converter for the Markdown flexsweep itself writes (summary.md,
//! search.md, falsify.md, margin.md, report.md): ATX headings, paragraphs, pipe tables (with
//! `\|` inside cells), `-` lists, `**bold**`, `` `code` `` and images (`![alt](path)`, handed to
//! a callback that returns the HTML to put in their place, e.g. the figure's inline SVG).

/// `text` with `&`, `<`, `>` and `"` escaped for HTML text and attribute values.
pub fn escape(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            c => s.push(c),
        }
    }
    s
}

/// One line of Markdown inline syntax as HTML: escapes, then `**bold**`, `` `code` ``, `\|` and
/// images (`image(alt, path)` gives their HTML).
pub fn inline(text: &str, image: &mut dyn FnMut(&str, &str) -> String) -> String {
    let mut out = String::new();
    let mut rest = text;
    let mut bold = false;
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix("\\|") {
            out.push('|');
            rest = r;
        } else if let Some(r) = rest.strip_prefix("**") {
            out.push_str(if bold { "</strong>" } else { "<strong>" });
            bold = !bold;
            rest = r;
        } else if let Some(r) = rest.strip_prefix('`') {
            match r.find('`') {
                Some(end) => {
                    out.push_str(&format!("<code>{}</code>", escape(&r[..end])));
                    rest = &r[end + 1..];
                }
                None => {
                    out.push('`');
                    rest = r;
                }
            }
        } else if let Some(img) = rest.strip_prefix("![").and_then(|r| parse_image(r)) {
            let (alt, path, after) = img;
            out.push_str(&image(alt, path));
            rest = after;
        } else {
            let c = rest.chars().next().expect("rest is not empty");
            out.push_str(&escape(&c.to_string()));
            rest = &rest[c.len_utf8()..];
        }
    }
    if bold {
        out.push_str("</strong>");
    }
    out
}

/// `alt](path)rest` as (alt, path, rest), after a `![`.
fn parse_image(r: &str) -> Option<(&str, &str, &str)> {
    let close = r.find("](")?;
    let end = r[close + 2..].find(')')? + close + 2;
    Some((&r[..close], &r[close + 2..end], &r[end + 1..]))
}

/// The cells of a table row `| a | b \| c |` (a `\|` stays inside its cell).
fn cells(line: &str) -> Vec<&str> {
    let t = line.trim();
    let t = t.strip_prefix('|').unwrap_or(t);
    let t = t.strip_suffix('|').unwrap_or(t);
    let mut out = Vec::new();
    let (bytes, mut start, mut i) = (t.as_bytes(), 0, 0);
    while i < bytes.len() {
        if bytes[i] == b'\\' && bytes.get(i + 1) == Some(&b'|') {
            i += 2;
            continue;
        }
        if bytes[i] == b'|' {
            out.push(t[start..i].trim());
            start = i + 1;
        }
        i += 1;
    }
    out.push(t[start..].trim());
    out
}

/// Whether a line is a table's alignment row (`|---|---:|`).
fn is_rule(line: &str) -> bool {
    let t = line.trim();
    t.starts_with('|') && t.contains('-') && t.chars().all(|c| matches!(c, '|' | '-' | ':' | ' '))
}

/// Markdown text as HTML (block structure: headings, tables, lists, code fences, paragraphs).
pub fn to_html(md: &str, image: &mut dyn FnMut(&str, &str) -> String) -> String {
    let lines: Vec<&str> = md.lines().collect();
    let mut out = String::new();
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        let t = line.trim();
        if t.is_empty() {
            i += 1;
        } else if t.starts_with("```") {
            out.push_str("<pre>");
            i += 1;
            while i < lines.len() && !lines[i].trim().starts_with("```") {
                out.push_str(&escape(lines[i]));
                out.push('\n');
                i += 1;
            }
            out.push_str("</pre>\n");
            i += 1;
        } else if t.starts_with('#') {
            let level = t.chars().take_while(|&c| c == '#').count().min(6);
            let text = t[level..].trim();
            out.push_str(&format!("<h{level}>{}</h{level}>\n", inline(text, image)));
            i += 1;
        } else if t.starts_with('|') && lines.get(i + 1).is_some_and(|l| is_rule(l)) {
            let align: Vec<&str> = cells(lines[i + 1])
                .iter()
                .map(|c| if c.ends_with(':') { "right" } else { "left" })
                .collect();
            out.push_str("<table class=\"md\">\n<thead><tr>");
            for c in cells(line) {
                out.push_str(&format!("<th>{}</th>", inline(c, image)));
            }
            out.push_str("</tr></thead>\n<tbody>\n");
            i += 2;
            while i < lines.len() && lines[i].trim().starts_with('|') {
                out.push_str("<tr>");
                for (k, c) in cells(lines[i]).iter().enumerate() {
                    let a = align.get(k).copied().unwrap_or("left");
                    out.push_str(&format!(
                        "<td style=\"text-align:{a}\">{}</td>",
                        inline(c, image)
                    ));
                }
                out.push_str("</tr>\n");
                i += 1;
            }
            out.push_str("</tbody></table>\n");
        } else if t.starts_with("- ") || t.starts_with("* ") {
            out.push_str("<ul>\n");
            while i < lines.len() {
                let l = lines[i].trim();
                if let Some(item) = l.strip_prefix("- ").or_else(|| l.strip_prefix("* ")) {
                    out.push_str(&format!("<li>{}", inline(item, image)));
                } else if !l.is_empty() && lines[i].starts_with("  ") {
                    out.push_str(&format!(" {}", inline(l, image)));
                } else {
                    break;
                }
                i += 1;
                let next = lines.get(i).map(|l| l.trim()).unwrap_or("");
                if next.starts_with("- ") || next.starts_with("* ") || next.is_empty() {
                    out.push_str("</li>\n");
                }
            }
            out.push_str("</ul>\n");
        } else {
            let mut para = Vec::new();
            while i < lines.len() {
                let l = lines[i].trim();
                if l.is_empty() || l.starts_with('#') || l.starts_with('|') || l.starts_with("```")
                {
                    break;
                }
                if !para.is_empty() && (l.starts_with("- ") || l.starts_with("* ")) {
                    break;
                }
                para.push(l);
                i += 1;
            }
            out.push_str(&format!("<p>{}</p>\n", inline(&para.join(" "), image)));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plain(md: &str) -> String {
        to_html(md, &mut |alt, path| format!("[{alt}:{path}]"))
    }

    #[test]
    fn headings_tables_lists_and_inline() {
        let h = plain("# A `b` <c>\n\n**4 instances**: x & y\n\n| m | v |\n|---|---:|\n| max \\|e\\| | 1 |\n\n- one\n- two\n\n![fig](figures/a.png)\n");
        assert!(h.contains("<h1>A <code>b</code> &lt;c&gt;</h1>"), "{h}");
        assert!(
            h.contains("<p><strong>4 instances</strong>: x &amp; y</p>"),
            "{h}"
        );
        assert!(h.contains("<th>m</th><th>v</th>"), "{h}");
        assert!(
            h.contains(
                "<td style=\"text-align:left\">max |e|</td><td style=\"text-align:right\">1</td>"
            ),
            "{h}"
        );
        assert!(h.contains("<ul>\n<li>one</li>\n<li>two</li>\n</ul>"), "{h}");
        assert!(h.contains("[fig:figures/a.png]"), "{h}");
    }
}

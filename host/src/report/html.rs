//! `index.html`: the report's `README.md` as one HTML page, with the same figures. Only what
//! the report itself writes is understood: headings, paragraphs, pipe tables, bullet lists,
//! images on a line of their own, and `code`.

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Escape `s` and turn its `code` spans into `<code>`.
fn inline(s: &str) -> String {
    let mut out = String::new();
    for (i, part) in escape(s).split('`').enumerate() {
        if i % 2 == 1 {
            out += &format!("<code>{part}</code>");
        } else {
            out += part;
        }
    }
    out
}

fn cells(line: &str) -> Vec<&str> {
    let t = line.trim().trim_start_matches('|').trim_end_matches('|');
    t.split('|').map(str::trim).collect()
}

/// The page for `markdown` (the report's README), titled `title`.
pub fn page(title: &str, markdown: &str) -> String {
    let mut body = String::new();
    let mut para: Vec<&str> = Vec::new();
    let mut table: Vec<&str> = Vec::new();
    let mut list: Vec<&str> = Vec::new();
    let flush =
        |body: &mut String, para: &mut Vec<&str>, table: &mut Vec<&str>, list: &mut Vec<&str>| {
            if !para.is_empty() {
                *body += &format!("<p>{}</p>\n", inline(&para.join(" ")));
                para.clear();
            }
            if !table.is_empty() {
                *body += "<table>\n";
                for (i, row) in table.iter().enumerate() {
                    if i == 1 && row.contains("---") {
                        continue;
                    }
                    let tag = if i == 0 { "th" } else { "td" };
                    *body += "<tr>";
                    for c in cells(row) {
                        *body += &format!("<{tag}>{}</{tag}>", inline(c));
                    }
                    *body += "</tr>\n";
                }
                *body += "</table>\n";
                table.clear();
            }
            if !list.is_empty() {
                *body += "<ul>\n";
                for item in list.iter() {
                    *body += &format!("<li>{}</li>\n", inline(item));
                }
                *body += "</ul>\n";
                list.clear();
            }
        };
    for line in markdown.lines() {
        let t = line.trim();
        if t.starts_with('|') {
            if table.is_empty() {
                flush(&mut body, &mut para, &mut table, &mut list);
            }
            table.push(t);
            continue;
        }
        if let Some(item) = t.strip_prefix("- ") {
            if list.is_empty() {
                flush(&mut body, &mut para, &mut table, &mut list);
            }
            list.push(item);
            continue;
        }
        let text = !t.is_empty() && !t.starts_with('#') && !t.starts_with("![");
        // A text line continues its paragraph; anything else ends what came before.
        if !text || !table.is_empty() || !list.is_empty() {
            flush(&mut body, &mut para, &mut table, &mut list);
        }
        if t.is_empty() {
            continue;
        }
        if let Some(h) = t.strip_prefix("## ") {
            body += &format!("<h2>{}</h2>\n", inline(h));
        } else if let Some(h) = t.strip_prefix("# ") {
            body += &format!("<h1>{}</h1>\n", inline(h));
        } else if let Some((alt, src)) = t
            .strip_prefix("![")
            .and_then(|r| r.strip_suffix(')'))
            .and_then(|r| r.split_once("]("))
        {
            body += &format!(
                "<figure><img src=\"{}\" alt=\"{}\"></figure>\n",
                escape(src),
                escape(alt)
            );
        } else {
            para.push(t);
        }
    }
    flush(&mut body, &mut para, &mut table, &mut list);
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n\
         <style>body{{font-family:sans-serif;max-width:1500px;margin:2em auto;padding:0 1em}}\
         table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #bbb;padding:3px 8px;\
         text-align:right}}td:first-child,th:first-child{{text-align:left}}img{{max-width:100%}}\
         code{{background:#f3f3f3}}</style>\n</head>\n<body>\n{body}</body>\n</html>\n",
        escape(title)
    )
}

#[cfg(test)]
mod tests {
    use super::page;

    #[test]
    fn page_has_every_part() {
        let md = "# T <x>\n\nsome `a&b` text\nmore\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n- one\n- two\n\n![cdf](cdf.svg)\n";
        let h = page("T", md);
        assert!(h.contains("<h1>T &lt;x&gt;</h1>"));
        assert!(h.contains("<p>some <code>a&amp;b</code> text more</p>"));
        assert!(h.contains("<tr><th>a</th><th>b</th></tr>\n<tr><td>1</td><td>2</td></tr>"));
        assert!(h.contains("<li>one</li>\n<li>two</li>"));
        assert!(h.contains("<img src=\"cdf.svg\" alt=\"cdf\">"));
        assert!(h.ends_with("</html>\n"));
    }
}

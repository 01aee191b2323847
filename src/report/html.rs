//! Self-contained HTML reports: one file with its styles inline, figures inlined as SVG text
//! or as PNG data URIs, and nothing fetched from anywhere (no scripts, no web fonts, no
//! external style sheets), so it reads the same offline and years later.
//!
//! ```
//! use rrs3::report::html::{HtmlDocument, Table};
//! let mut doc = HtmlDocument::new("rrs3 report");
//! doc.section("Actuators")
//!     .paragraph("Peak torques over the default trajectory.")
//!     .table(&Table::new(&["actuator", "peak τ (N·m)"]).row(&["1", "412.3"]));
//! let html = doc.to_html();
//! assert!(html.contains("<table") && !html.contains("src=\"http"));
//! ```

use std::fmt::Write as _;
use std::path::Path;

use base64::Engine as _;

use super::{write_atomic, ReportError};

/// Escapes text for HTML element content and attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// A table: header cells, rows of text cells, an optional caption. Cells that read as
/// numbers are right-aligned in tabular figures.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    caption: Option<String>,
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

fn looks_numeric(cell: &str) -> bool {
    let t = cell.trim().replace('\u{2212}', "-");
    let t = t.trim_end_matches(['%', '°']);
    !t.is_empty() && t.parse::<f64>().is_ok()
}

impl Table {
    /// A table with these column headings.
    pub fn new(header: &[&str]) -> Table {
        Table {
            caption: None,
            header: header.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }
    /// Sets the caption shown above the table.
    pub fn caption(mut self, caption: &str) -> Table {
        self.caption = Some(caption.to_string());
        self
    }
    /// Appends a row (text cells).
    pub fn row<S: AsRef<str>>(mut self, cells: &[S]) -> Table {
        self.push_row(cells);
        self
    }
    /// Appends a row in place.
    pub fn push_row<S: AsRef<str>>(&mut self, cells: &[S]) {
        self.rows
            .push(cells.iter().map(|c| c.as_ref().to_string()).collect());
    }
    /// Number of rows (without the header).
    pub fn len(&self) -> usize {
        self.rows.len()
    }
    /// Whether the table has no rows.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The table as an HTML `<table>` element.
    pub fn to_html(&self) -> String {
        let mut h = String::from("<table>\n");
        if let Some(c) = &self.caption {
            let _ = writeln!(h, "<caption>{}</caption>", escape(c));
        }
        if !self.header.is_empty() {
            h.push_str("<thead><tr>");
            for c in &self.header {
                let _ = write!(h, "<th>{}</th>", escape(c));
            }
            h.push_str("</tr></thead>\n");
        }
        h.push_str("<tbody>\n");
        for row in &self.rows {
            h.push_str("<tr>");
            for c in row {
                if looks_numeric(c) {
                    let _ = write!(h, "<td class=\"num\">{}</td>", escape(c));
                } else {
                    let _ = write!(h, "<td>{}</td>", escape(c));
                }
            }
            h.push_str("</tr>\n");
        }
        h.push_str("</tbody>\n</table>\n");
        h
    }
}

const STYLE: &str = "\
body{font-family:\"DejaVu Sans\",\"Segoe UI\",Helvetica,Arial,sans-serif;color:#1d1d1f;\
background:#fff;margin:0;line-height:1.5}\
main{max-width:1240px;margin:0 auto;padding:24px 32px 64px}\
h1{font-size:1.9em;margin:0.4em 0 0.1em}\
h2{font-size:1.4em;margin:1.8em 0 0.4em;padding-bottom:0.2em;border-bottom:1px solid #ddd}\
h3{font-size:1.15em;margin:1.4em 0 0.3em}\
p.subtitle{color:#555;margin-top:0}\
nav{background:#f6f7f9;border:1px solid #e3e5e8;border-radius:6px;padding:8px 20px;margin:16px 0}\
nav ol{margin:6px 0;padding-left:1.4em}\
a{color:#1f5fa8}\
figure{margin:18px 0 26px;text-align:center}\
figure svg,figure img{max-width:100%;height:auto;border:1px solid #eee}\
figcaption{color:#444;font-size:0.92em;margin-top:6px;text-align:left}\
table{border-collapse:collapse;margin:12px 0 22px;font-size:0.93em}\
caption{text-align:left;font-weight:bold;padding-bottom:6px}\
th,td{border:1px solid #d6d9dd;padding:4px 10px}\
th{background:#eef1f4;text-align:left}\
tbody tr:nth-child(even){background:#fafbfc}\
td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}\
pre{background:#f6f7f9;border:1px solid #e3e5e8;border-radius:4px;padding:10px 14px;\
overflow-x:auto;font-size:0.88em;line-height:1.35}\
footer{color:#777;font-size:0.85em;margin-top:48px;border-top:1px solid #eee;padding-top:8px}";

/// A self-contained HTML document under construction. Sections (`h2`) get anchors and a
/// table of contents at the top; figures are numbered.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HtmlDocument {
    title: String,
    subtitle: Option<String>,
    body: String,
    toc: Vec<(String, String)>,
    figures: usize,
    footer: Option<String>,
}

impl HtmlDocument {
    /// An empty document with this title (shown as `<h1>` and in `<title>`).
    pub fn new(title: &str) -> HtmlDocument {
        HtmlDocument {
            title: title.to_string(),
            ..HtmlDocument::default()
        }
    }
    /// A line under the title.
    pub fn subtitle(&mut self, text: &str) -> &mut Self {
        self.subtitle = Some(text.to_string());
        self
    }
    /// A small print line at the bottom.
    pub fn footer(&mut self, text: &str) -> &mut Self {
        self.footer = Some(text.to_string());
        self
    }
    /// Starts a section: an `<h2>` with an anchor, listed in the table of contents.
    pub fn section(&mut self, title: &str) -> &mut Self {
        let id = format!("s{}", self.toc.len() + 1);
        let _ = writeln!(self.body, "<h2 id=\"{id}\">{}</h2>", escape(title));
        self.toc.push((id, title.to_string()));
        self
    }
    /// A sub-heading (`<h3>`).
    pub fn subsection(&mut self, title: &str) -> &mut Self {
        let _ = writeln!(self.body, "<h3>{}</h3>", escape(title));
        self
    }
    /// A paragraph of plain text (escaped).
    pub fn paragraph(&mut self, text: &str) -> &mut Self {
        let _ = writeln!(self.body, "<p>{}</p>", escape(text));
        self
    }
    /// A bulleted list of plain-text items.
    pub fn list<S: AsRef<str>>(&mut self, items: &[S]) -> &mut Self {
        self.body.push_str("<ul>\n");
        for i in items {
            let _ = writeln!(self.body, "<li>{}</li>", escape(i.as_ref()));
        }
        self.body.push_str("</ul>\n");
        self
    }
    /// A pre-formatted block (escaped), e.g. a model file or a command line.
    pub fn pre(&mut self, text: &str) -> &mut Self {
        let _ = writeln!(self.body, "<pre>{}</pre>", escape(text));
        self
    }
    /// A table.
    pub fn table(&mut self, table: &Table) -> &mut Self {
        self.body.push_str(&table.to_html());
        self
    }
    /// Trusted HTML inserted as is (the caller guarantees it fetches nothing).
    pub fn raw_html(&mut self, html: &str) -> &mut Self {
        self.body.push_str(html);
        self.body.push('\n');
        self
    }
    /// A numbered figure from SVG text (inlined), with a caption.
    pub fn figure_svg(&mut self, svg: &str, caption: &str) -> &mut Self {
        // Drop an XML prolog if present: it is not allowed inside HTML.
        let svg = match svg.find("<svg") {
            Some(k) => &svg[k..],
            None => svg,
        };
        self.figures += 1;
        let _ = writeln!(
            self.body,
            "<figure id=\"fig{n}\">\n{svg}\n<figcaption><b>Figure {n}.</b> {}</figcaption>\n</figure>",
            escape(caption),
            n = self.figures
        );
        self
    }
    /// A numbered figure from PNG bytes (a base64 data URI), with a caption.
    pub fn figure_png(&mut self, png: &[u8], caption: &str) -> &mut Self {
        self.figures += 1;
        let data = base64::engine::general_purpose::STANDARD.encode(png);
        let _ = writeln!(
            self.body,
            "<figure id=\"fig{n}\">\n<img alt=\"{alt}\" src=\"data:image/png;base64,{data}\">\n<figcaption><b>Figure {n}.</b> {alt}</figcaption>\n</figure>",
            alt = escape(caption),
            n = self.figures
        );
        self
    }
    /// Number of figures so far.
    pub fn figure_count(&self) -> usize {
        self.figures
    }

    /// The whole document.
    pub fn to_html(&self) -> String {
        let mut h = String::with_capacity(self.body.len() + 4096);
        h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
        h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
        let _ = writeln!(h, "<title>{}</title>", escape(&self.title));
        let _ = writeln!(h, "<style>{STYLE}</style>\n</head>\n<body>\n<main>");
        let _ = writeln!(h, "<h1>{}</h1>", escape(&self.title));
        if let Some(s) = &self.subtitle {
            let _ = writeln!(h, "<p class=\"subtitle\">{}</p>", escape(s));
        }
        if self.toc.len() > 1 {
            h.push_str("<nav><b>Contents</b>\n<ol>\n");
            for (id, t) in &self.toc {
                let _ = writeln!(h, "<li><a href=\"#{id}\">{}</a></li>", escape(t));
            }
            h.push_str("</ol>\n</nav>\n");
        }
        h.push_str(&self.body);
        if let Some(f) = &self.footer {
            let _ = writeln!(h, "<footer>{}</footer>", escape(f));
        }
        h.push_str("</main>\n</body>\n</html>\n");
        h
    }

    /// Writes the document to `path` atomically.
    pub fn save(&self, path: &Path) -> Result<(), ReportError> {
        write_atomic(path, self.to_html().as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escaping_and_alignment() {
        assert_eq!(escape("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
        assert!(looks_numeric("\u{2212}12.5") && looks_numeric("3%") && looks_numeric("1e-9"));
        assert!(!looks_numeric("ooo") && !looks_numeric(""));
        let t = Table::new(&["a", "b"]).row(&["x<y", "1.5"]).to_html();
        assert!(t.contains("<td>x&lt;y</td><td class=\"num\">1.5</td>"));
    }
}

//! `report.html`: one self-contained page beside a command's outputs — title, the command and
//! version that made it, sections of text, figures (paths relative to the page) and tables
//! (ours next to the paper's where there is one). Text is HTML-escaped; the page has no
//! scripts and no external style sheet. [`Report::write`] refuses a figure that does not
//! exist beside the page, so a written report references only files that exist.
//!
//! Use (as `demo`, `compare` and `reproduce` do):
//! ```no_run
//! use fluidbed_tracking::report::{Report, Table};
//! let mut r = Report::new("fluidbed reproduce", "fluidbed reproduce --out runs/r", "0.1.0");
//! let s = r.section("Fig. 9: H and λ against U/U_if");
//! s.figure("h_lambda.png", "ours (blue) and the paper's (red)");
//! s.table(Table::new("Table 1", &["case", "H (m) ours", "H (m) paper"]));
//! r.write(std::path::Path::new("runs/r/report.html")).unwrap();
//! ```

use std::fmt::Write;
use std::path::Path;

/// The file name a command writes its report to, beside its outputs.
pub const REPORT_FILE: &str = "report.html";

/// Escapes `&`, `<`, `>`, `"` and `'` for HTML text and attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// A table: a caption, a header row and rows of cells (text).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    pub caption: String,
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Table {
    pub fn new(caption: &str, header: &[&str]) -> Self {
        Table {
            caption: caption.into(),
            header: header.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row.
    pub fn row(&mut self, cells: Vec<String>) -> &mut Self {
        self.rows.push(cells);
        self
    }

    /// A table from CSV text (first line the header); numbers with more than 4 decimals are
    /// shown with 4 significant decimals.
    pub fn from_csv(caption: &str, text: &str) -> Result<Self, String> {
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .flexible(true)
            .from_reader(text.as_bytes());
        let header = reader
            .headers()
            .map_err(|e| e.to_string())?
            .iter()
            .map(String::from)
            .collect();
        let mut rows = Vec::new();
        for r in reader.records() {
            let r = r.map_err(|e| e.to_string())?;
            rows.push(r.iter().map(tidy_number).collect());
        }
        Ok(Table {
            caption: caption.into(),
            header,
            rows,
        })
    }
}

fn tidy_number(s: &str) -> String {
    match s.parse::<f64>() {
        Ok(v) if s.contains('.') && s.len() > 8 => format!("{v:.4}"),
        _ => s.to_string(),
    }
}

/// A figure: an image path relative to the page and a caption.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    pub path: String,
    pub caption: String,
}

/// One section of the page.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Section {
    pub heading: String,
    pub paragraphs: Vec<String>,
    pub figures: Vec<Figure>,
    pub tables: Vec<Table>,
}

impl Section {
    pub fn paragraph(&mut self, text: &str) -> &mut Self {
        self.paragraphs.push(text.into());
        self
    }

    /// A figure at `path`, relative to the page's directory.
    pub fn figure(&mut self, path: &str, caption: &str) -> &mut Self {
        self.figures.push(Figure {
            path: path.into(),
            caption: caption.into(),
        });
        self
    }

    pub fn table(&mut self, t: Table) -> &mut Self {
        self.tables.push(t);
        self
    }
}

/// A report page.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    pub title: String,
    /// The command line that made it.
    pub command: String,
    /// The version of fluidbed that made it.
    pub version: String,
    pub sections: Vec<Section>,
}

const STYLE: &str = "body{font-family:DejaVu Sans,Arial,sans-serif;max-width:1100px;margin:2em auto;\
padding:0 1em;color:#222}h1{font-size:1.6em}h2{font-size:1.25em;border-bottom:1px solid #ccc;\
padding-bottom:.2em;margin-top:1.6em}code{background:#f3f3f3;padding:.1em .3em}\
figure{margin:1em 0}img{max-width:100%;border:1px solid #ddd}figcaption{font-size:.9em;color:#555}\
table{border-collapse:collapse;margin:1em 0;font-size:.9em}caption{text-align:left;font-weight:bold;\
padding:.3em 0}th,td{border:1px solid #bbb;padding:.25em .6em;text-align:right}\
th{background:#eee}td:first-child,th:first-child{text-align:left}";

impl Report {
    pub fn new(title: &str, command: &str, version: &str) -> Self {
        Report {
            title: title.into(),
            command: command.into(),
            version: version.into(),
            sections: Vec::new(),
        }
    }

    /// Appends a section and returns it.
    pub fn section(&mut self, heading: &str) -> &mut Section {
        self.sections.push(Section {
            heading: heading.into(),
            ..Section::default()
        });
        let last = self.sections.len() - 1;
        &mut self.sections[last]
    }

    /// Every file the page references (relative paths).
    pub fn referenced_files(&self) -> Vec<&str> {
        self.sections
            .iter()
            .flat_map(|s| s.figures.iter().map(|f| f.path.as_str()))
            .collect()
    }

    /// The page.
    pub fn to_html(&self) -> String {
        let mut h = String::new();
        let _ = write!(
            h,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
             <title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{}</h1>\n\
             <p>Made by fluidbed {} with <code>{}</code></p>\n",
            escape(&self.title),
            escape(&self.title),
            escape(&self.version),
            escape(&self.command)
        );
        for s in &self.sections {
            let _ = writeln!(h, "<h2>{}</h2>", escape(&s.heading));
            for p in &s.paragraphs {
                let _ = writeln!(h, "<p>{}</p>", escape(p));
            }
            for f in &s.figures {
                let _ = writeln!(
                    h,
                    "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>",
                    escape(&f.path),
                    escape(&f.caption),
                    escape(&f.caption)
                );
            }
            for t in &s.tables {
                let _ = writeln!(h, "<table>\n<caption>{}</caption>", escape(&t.caption));
                h.push_str("<tr>");
                for c in &t.header {
                    let _ = write!(h, "<th>{}</th>", escape(c));
                }
                h.push_str("</tr>\n");
                for r in &t.rows {
                    h.push_str("<tr>");
                    for c in r {
                        let _ = write!(h, "<td>{}</td>", escape(c));
                    }
                    h.push_str("</tr>\n");
                }
                h.push_str("</table>\n");
            }
        }
        h.push_str("</body>\n</html>\n");
        h
    }

    /// Writes the page to `path` atomically; every figure must exist relative to the page's
    /// directory.
    pub fn write(&self, path: &Path) -> Result<(), String> {
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        for f in self.referenced_files() {
            if !dir.join(f).is_file() {
                return Err(format!(
                    "{}: the report's figure {f} does not exist in {}",
                    path.display(),
                    dir.display()
                ));
            }
        }
        let mut tmp =
            tempfile::NamedTempFile::new_in(dir).map_err(|e| format!("{}: {e}", path.display()))?;
        crate::truth::world_readable(tmp.as_file())
            .map_err(|e| format!("{}: {e}", path.display()))?;
        std::io::Write::write_all(&mut tmp, self.to_html().as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))?;
        tmp.persist(path)
            .map_err(|e| format!("{}: {}", path.display(), e.error))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_text_and_refuses_missing_figures() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("a.png"), b"png").unwrap();
        let mut r = Report::new("θ <test>", "fluidbed x --labels 'a&b'", "0.1.0");
        let s = r.section("one");
        s.paragraph("1 < 2").figure("a.png", "fig \"a\"");
        s.table(Table::from_csv("t", "q,ours,paper\nH_m,0.0912345678,0.09\n").unwrap());
        let html = r.to_html();
        assert!(html.contains("θ &lt;test&gt;") && html.contains("&#39;a&amp;b&#39;"));
        assert!(html.contains("<td>0.0912</td><td>0.09</td>"), "{html}");
        let page = dir.path().join(REPORT_FILE);
        r.write(&page).unwrap();
        assert!(std::fs::read_to_string(&page)
            .unwrap()
            .contains("src=\"a.png\""));
        r.section("two").figure("missing.png", "");
        assert!(r.write(&page).unwrap_err().contains("missing.png"));
    }
}

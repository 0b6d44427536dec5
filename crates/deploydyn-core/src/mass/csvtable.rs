//! A minimal reader for numeric CSV tables (the table law and the table body).
//!
//! Format: the first line that is neither blank nor a `#` comment is the header of column names
//! (any order); every later non-blank, non-comment line is one row of comma-separated finite
//! numbers, as many as there are columns. A column named `t_s` must strictly increase. Every
//! error names the file and the 1-based line number of the file (comments and blank lines count).

use crate::error::CoreError;
use std::path::Path;

/// A parsed table: column names, columns, and the 1-based file line of every row.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct CsvTable {
    /// Column names, required ones first (in the order asked), then the optional ones present.
    pub names: Vec<String>,
    /// One vector per name.
    pub columns: Vec<Vec<f64>>,
    /// 1-based file line of each row.
    pub lines: Vec<usize>,
}

impl CsvTable {
    /// The column called `name`, if present.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names.iter().position(|n| n == name).map(|i| self.columns[i].as_slice())
    }
}

/// Read the CSV file at `path` whose columns are every name of `required` and any of `optional`
/// (no others). Returns the column names (required ones in the order given, then the optional
/// ones present, in the order given) and the matching columns of values.
///
/// `key` is the scenario key reported in errors (for example `bodies[1].file`). Errors: the file
/// cannot be read, no header, an unknown, duplicate or missing column, a row with the wrong number
/// of fields, a field that is not a finite number, a `t_s` that does not strictly increase, or no
/// data rows; each message names the file and the 1-based line.
pub fn read_csv_columns(
    path: &Path,
    key: &str,
    required: &[&str],
    optional: &[&str],
) -> Result<(Vec<String>, Vec<Vec<f64>>), CoreError> {
    let t = read_csv_table(path, key, required, optional)?;
    Ok((t.names, t.columns))
}

/// [`read_csv_columns`] also returning each row's file line.
pub(crate) fn read_csv_table(
    path: &Path,
    key: &str,
    required: &[&str],
    optional: &[&str],
) -> Result<CsvTable, CoreError> {
    let file = path.display().to_string();
    let text = read_regular_file(path, key, &file)?;
    // A UTF-8 byte-order mark (spreadsheets write one) is not part of the first column's name.
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let allowed_cols = || {
        let mut s = required.join(",");
        if !optional.is_empty() {
            s.push_str(&format!(" (optional: {})", optional.join(",")));
        }
        format!("a header with the columns {s}")
    };
    let mut lines =
        text.lines().enumerate().map(|(i, l)| (i + 1, l.trim())).filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (hline, header) =
        lines.next().ok_or_else(|| CoreError::config(key, &file, "has no header line", allowed_cols()))?;
    let header: Vec<&str> = header.split(',').map(str::trim).collect();
    let (slots, seen) = header_slots(key, &file, hline, &header, required, optional, &allowed_cols)?;
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); seen.len()];
    let mut row_lines = Vec::new();
    let t_slot = header.iter().position(|n| *n == "t_s").map(|i| slots[i]);
    for (ln, line) in lines {
        parse_row(key, &file, ln, line, &header, &slots, &mut cols)?;
        if let Some(ts) = t_slot {
            let c = &cols[ts];
            if c.len() >= 2 && c[c.len() - 1] <= c[c.len() - 2] {
                return Err(CoreError::config(
                    key,
                    c[c.len() - 1],
                    format!("t_s does not increase in {file} line {ln} (previous row {})", c[c.len() - 2]),
                    "strictly increasing t_s",
                ));
            }
        }
        row_lines.push(ln);
    }
    if row_lines.is_empty() {
        return Err(CoreError::config(key, &file, "has no data rows", "at least one row"));
    }
    let mut names = Vec::new();
    let mut columns = Vec::new();
    for (s, col) in cols.into_iter().enumerate() {
        if seen[s] {
            names.push(if s < required.len() { required[s] } else { optional[s - required.len()] }.to_string());
            columns.push(col);
        }
    }
    Ok(CsvTable { names, columns, lines: row_lines })
}

/// The output slot of every header column, and which slots the header fills; errors for a
/// duplicate, an unknown or a missing column.
fn header_slots(
    key: &str,
    file: &str,
    hline: usize,
    header: &[&str],
    required: &[&str],
    optional: &[&str],
    allowed_cols: &dyn Fn() -> String,
) -> Result<(Vec<usize>, Vec<bool>), CoreError> {
    // Map every file column to its output slot.
    let slot_of_name = |name: &str| -> Option<usize> {
        if let Some(i) = required.iter().position(|r| *r == name) {
            return Some(i);
        }
        optional.iter().position(|o| *o == name).map(|i| required.len() + i)
    };
    let mut slots = Vec::with_capacity(header.len());
    let mut seen = vec![false; required.len() + optional.len()];
    let mut unknown = Vec::new();
    for name in header {
        if name.is_empty() {
            return Err(CoreError::config(
                key,
                "(empty)",
                format!("is a column name in {file} line {hline} (a trailing or doubled comma in the header?)"),
                allowed_cols(),
            ));
        }
        match slot_of_name(name) {
            Some(s) if seen[s] => {
                return Err(CoreError::config(
                    key,
                    shown(name),
                    format!("is a duplicate column in {file} line {hline}"),
                    allowed_cols(),
                ))
            }
            Some(s) => {
                seen[s] = true;
                slots.push(s);
            }
            None => unknown.push(*name),
        }
    }
    if !unknown.is_empty() {
        return Err(CoreError::config(
            key,
            unknown.iter().map(|u| shown(u)).collect::<Vec<_>>().join(","),
            format!("are unknown columns in {file} line {hline}"),
            allowed_cols(),
        ));
    }
    let missing: Vec<&str> = required.iter().enumerate().filter(|(i, _)| !seen[*i]).map(|(_, r)| *r).collect();
    if !missing.is_empty() {
        return Err(CoreError::config(
            key,
            missing.join(","),
            format!("are missing columns in {file} line {hline}"),
            allowed_cols(),
        ));
    }
    Ok((slots, seen))
}

/// Parse one data line into the columns (finite numbers, one field per header column).
fn parse_row(
    key: &str,
    file: &str,
    ln: usize,
    line: &str,
    header: &[&str],
    slots: &[usize],
    cols: &mut [Vec<f64>],
) -> Result<(), CoreError> {
    let mut n_fields = 0;
    for (j, field) in line.split(',').enumerate() {
        n_fields += 1;
        if j >= slots.len() {
            continue;
        }
        let f = field.trim();
        let x: f64 = f.parse().map_err(|_| {
            CoreError::config(
                key,
                shown(f),
                format!("is not a number in {file} line {ln}, column {}", header[j]),
                "finite numbers",
            )
        })?;
        if !x.is_finite() {
            return Err(CoreError::config(
                key,
                shown(f),
                format!("is not finite in {file} line {ln}, column {}", header[j]),
                "finite numbers",
            ));
        }
        cols[slots[j]].push(x);
    }
    if n_fields != slots.len() {
        return Err(CoreError::config(
            key,
            n_fields,
            format!("fields in {file} line {ln}, expected {}", slots.len()),
            "one field per header column",
        ));
    }
    Ok(())
}

/// Largest table file read [bytes] (64 MiB: a million rows of thirteen numbers fit).
pub const MAX_TABLE_BYTES: u64 = 64 << 20;

/// The text of a regular file of at most [`MAX_TABLE_BYTES`]: a FIFO, a device, a directory or a
/// larger file is refused before it is read (a FIFO would block, `/dev/zero` would never end).
fn read_regular_file(path: &Path, key: &str, file: &str) -> Result<String, CoreError> {
    use std::io::Read;
    let unreadable =
        |e: std::io::Error| CoreError::config(key, file, format!("cannot be read ({e})"), "a readable CSV file");
    let meta = std::fs::metadata(path).map_err(unreadable)?;
    if !meta.is_file() {
        return Err(CoreError::config(
            key,
            file,
            "is not a regular file",
            "a regular CSV file (not a FIFO, device or directory)",
        ));
    }
    if meta.len() > MAX_TABLE_BYTES {
        return Err(CoreError::config(
            key,
            file,
            format!("is {} bytes, larger than the limit of {MAX_TABLE_BYTES} bytes", meta.len()),
            format!("a CSV file of at most {MAX_TABLE_BYTES} bytes"),
        ));
    }
    let mut text = String::new();
    std::fs::File::open(path)
        .map_err(unreadable)?
        .take(MAX_TABLE_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(unreadable)?;
    if text.len() as u64 > MAX_TABLE_BYTES {
        return Err(CoreError::config(
            key,
            file,
            "grew beyond the size limit while read",
            "a CSV file that does not change",
        ));
    }
    Ok(text)
}

/// A piece of the file as a message may show it: a short name or number as written, anything
/// else by its length only (a table path can name any file: its content never reaches a message).
fn shown(field: &str) -> String {
    let ok = (1..=40).contains(&field.len()) && field.chars().all(|c| c.is_ascii_alphanumeric() || "_.+-".contains(c));
    if ok {
        field.to_string()
    } else {
        format!("(a field of {} characters, not shown)", field.chars().count())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn temp_file(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("deploydyn-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn err(name: &str, text: &str) -> String {
        let p = temp_file(name, text);
        read_csv_columns(&p, "law.file", &["t_s", "progress"], &["progress_rate_1_s"]).unwrap_err().to_string()
    }

    #[test]
    fn reads_columns_in_any_order_with_comments() {
        let p = temp_file("ok.csv", "# comment\n\nprogress, t_s\n0,0\n\n# mid\n0.5, 1.5\n1,3\n");
        let (names, cols) = read_csv_columns(&p, "k", &["t_s", "progress"], &["progress_rate_1_s"]).unwrap();
        assert_eq!(names, vec!["t_s", "progress"]);
        assert_eq!(cols, vec![vec![0.0, 1.5, 3.0], vec![0.0, 0.5, 1.0]]);
    }

    /// B21 of the 0.2 robustness report: a UTF-8 byte-order mark gave an invisible unknown
    /// column; a trailing comma an empty one. The mark is skipped, the empty name is said.
    #[test]
    fn a_byte_order_mark_is_skipped_and_an_empty_column_is_named() {
        let p = temp_file("bom.csv", "\u{feff}t_s,progress\n0,0\n1,1\n");
        let (names, cols) = read_csv_columns(&p, "k", &["t_s", "progress"], &[]).unwrap();
        assert_eq!(names, vec!["t_s", "progress"]);
        assert_eq!(cols[1], vec![0.0, 1.0]);
        let e = err("trail.csv", "t_s,progress,\n0,0\n1,1\n");
        assert!(
            e.starts_with("law.file: (empty) is a column name in") && e.contains("trailing or doubled comma"),
            "{e}"
        );
    }

    #[test]
    fn errors_name_file_and_line() {
        let e = err("hdr.csv", "t_s,progress,bogus\n0,0,0\n");
        assert!(e.contains("bogus") && e.contains("hdr.csv") && e.contains("line 1"), "{e}");
        let e = err("miss.csv", "#c\nt_s\n0\n");
        assert!(e.contains("progress") && e.contains("missing") && e.contains("line 2"), "{e}");
        let e = err("mono.csv", "t_s,progress\n0,0\n# c\n1,0.5\n1,0.6\n");
        assert!(e.contains("does not increase") && e.contains("mono.csv") && e.contains("line 5"), "{e}");
        let e = err("nan.csv", "t_s,progress\n0,0\n1,NaN\n");
        assert!(e.contains("not finite") && e.contains("nan.csv") && e.contains("line 3"), "{e}");
        let e = err("text.csv", "t_s,progress\n0,abc\n");
        assert!(e.contains("not a number") && e.contains("line 2"), "{e}");
        let e = err("short.csv", "t_s,progress\n0,0\n1\n");
        assert!(e.contains("line 3"), "{e}");
        let e = err("dup.csv", "t_s,t_s,progress\n");
        assert!(e.contains("duplicate"), "{e}");
        let e = err("empty.csv", "# nothing\n");
        assert!(e.contains("no header"), "{e}");
        println!("example message: {e}");
    }

    /// A table path can name any file: only regular files are read, under a size cap, and what
    /// the file holds never appears in a message (B10, B12 of the 0.2 robustness report).
    #[test]
    fn special_and_secret_files_are_refused_without_echo() {
        let secret = temp_file("shadow.csv", "root:$6$Zq1xVs$k3yH/secret+hash=:20228:0:99999:7:::\n");
        let e = err_at(&secret);
        assert!(e.contains("unknown columns") && !e.contains("root") && !e.contains("secret"), "{e}");
        let e = err("field.csv", "t_s,progress\n0,$6$not/a+number=\n");
        assert!(e.contains("not a number") && !e.contains("$6$"), "{e}");
        let dir = std::env::temp_dir();
        let e = err_at(&dir);
        assert!(e.contains("is not a regular file"), "{e}");
        #[cfg(unix)]
        {
            let e = err_at(Path::new("/dev/zero"));
            assert!(e.contains("is not a regular file"), "{e}");
            let fifo = dir.join(format!("deploydyn-fifo-{}", std::process::id()));
            let _ = std::fs::remove_file(&fifo);
            let made = std::process::Command::new("mkfifo").arg(&fifo).status().map(|s| s.success()).unwrap_or(false);
            if made {
                let e = err_at(&fifo); // returns at once: the FIFO is never opened
                assert!(e.contains("is not a regular file"), "{e}");
                let _ = std::fs::remove_file(&fifo);
            }
        }
        let big = temp_file("big.csv", "");
        std::fs::File::options().write(true).open(&big).unwrap().set_len(MAX_TABLE_BYTES + 1).unwrap();
        let e = err_at(&big);
        assert!(e.contains("larger than the limit"), "{e}");
    }

    fn err_at(p: &Path) -> String {
        read_csv_columns(p, "law.file", &["t_s", "progress"], &[]).unwrap_err().to_string()
    }
}

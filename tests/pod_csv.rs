//! The snapshot reader: well-formed files load as written; malformed ones are refused with one line that
//! names the file, the line and the column.

use freepitch::pod::{decompose, read_queries, read_snapshots, ModeSelection, PodOptions};
use std::path::PathBuf;

fn file(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
    let p = dir.path().join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn params(names: &str) -> Vec<String> {
    names.split(',').map(str::to_string).collect()
}

/// The error message of reading `text` with `--params p`; asserts it is one line naming the file.
fn refusal(text: &str, p: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = file(&dir, "snap.csv", text);
    let msg = read_snapshots(&path, &params(p))
        .expect_err("must be refused")
        .to_string();
    assert!(msg.contains("snap.csv"), "names the file: {msg}");
    assert!(!msg.contains('\n'), "one line: {msg}");
    msg
}

#[test]
fn reads_params_points_comments_and_skips_text_columns() {
    let dir = tempfile::tempdir().unwrap();
    let path = file(
        &dir,
        "snap.csv",
        "# Cp over the chord\nname,alpha,h,x0,x1,\"x,2\"\nA,1,0, 0.5,1e-3,-2\nB,2,0.5,0.25,2E-3,-1.5\n\nC,3,1,0,0,7\n",
    );
    let s = read_snapshots(&path, &params("h,alpha")).unwrap();
    assert_eq!(s.params(), ["h", "alpha"]);
    assert_eq!(s.points(), ["x0", "x1", "x,2"]);
    assert_eq!(s.ignored_columns(), ["name"]);
    assert_eq!(s.configurations(), 3);
    assert_eq!(s.param_values()[1], vec![0.5, 2.0]);
    assert_eq!(s.row(0), [0.5, 1e-3, -2.0]);
    assert_eq!(s.row(2), [0.0, 0.0, 7.0]);
    assert_eq!(s.describe(2), "line 6");
    let q = read_queries(&path, &params("alpha")).unwrap();
    assert_eq!(q.values, vec![vec![1.0], vec![2.0], vec![3.0]]);
}

#[test]
fn ragged_rows_are_refused_with_their_line() {
    let short = refusal("a,x0,x1,x2\n1,2,3,4\n2,3,4\n", "a");
    assert!(
        short.contains(":3:") && short.contains("3 cells") && short.contains("'x2'"),
        "{short}"
    );
    let long = refusal("a,x0,x1\n1,2,3\n2,3,4\n3,4,5,6\n", "a");
    assert!(
        long.contains(":4:") && long.contains("4 cells") && long.contains("3 columns"),
        "{long}"
    );
}

#[test]
fn non_numeric_cells_are_refused_with_line_and_column() {
    let word = refusal("a,x0,x1\n1,2,3\n2,oops,4\n", "a");
    assert!(
        word.contains(":3:") && word.contains("'x0'") && word.contains("'oops'"),
        "{word}"
    );
    let empty = refusal("a,x0,x1\n1,2,3\n2,3,\n", "a");
    assert!(
        empty.contains(":3:") && empty.contains("'x1'") && empty.contains("empty cell"),
        "{empty}"
    );
    let nan = refusal("a,x0,x1\n1,2,3\n2,NaN,4\n", "a");
    assert!(
        nan.contains(":3:") && nan.contains("'x0'") && nan.contains("finite"),
        "{nan}"
    );
    let inf = refusal("a,x0,x1\n1,inf,3\n", "a");
    assert!(
        inf.contains(":2:") && inf.contains("'x0'") && inf.contains("finite"),
        "{inf}"
    );
    // A column that is text in the first row but numbers later: the first row is named.
    let late = refusal("a,x0,x1\n1,-,3\n2,3,4\n", "a");
    assert!(
        late.contains(":2:") && late.contains("'x0'") && late.contains("line 3"),
        "{late}"
    );
    let param = refusal("a,x0\nlow,1\nhigh,2\n", "a");
    assert!(
        param.contains(":2:") && param.contains("'a'") && param.contains("--params"),
        "{param}"
    );
}

#[test]
fn unknown_parameter_column_is_named() {
    let m = refusal("alpha,h,x0\n1,0,3\n", "alpha,height");
    assert!(
        m.contains("'height'") && m.contains("--params") && m.contains("alpha, h, x0"),
        "{m}"
    );
}

#[test]
fn empty_and_header_only_files_are_refused() {
    assert!(refusal("", "a").contains("empty file"));
    assert!(refusal("# only a comment\n", "a").contains("empty file"));
    assert!(refusal("a,x0,x1\n", "a").contains("no configurations"));
    assert!(refusal("a,name\n1,foo\n", "a").contains("no point columns"));
}

#[test]
fn header_problems_are_refused() {
    let twice = refusal("a,x0,x0\n1,2,3\n", "a");
    assert!(
        twice.contains(":1:") && twice.contains("'x0' appears twice"),
        "{twice}"
    );
    let unnamed = refusal("a,,x1\n1,2,3\n", "a");
    assert!(
        unnamed.contains(":1:") && unnamed.contains("column 2 has no name"),
        "{unnamed}"
    );
}

#[test]
fn fewer_configurations_than_modes_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = file(
        &dir,
        "snap.csv",
        "a,x0,x1,x2,x3\n1,1,2,3,4\n2,2,3,4,5\n3,0,1,0,1\n",
    );
    let s = read_snapshots(&path, &params("a")).unwrap();
    let opts = PodOptions {
        modes: ModeSelection::Count(4),
        ..PodOptions::default()
    };
    let m = decompose(&s, &opts).unwrap_err().to_string();
    assert!(
        m.contains("snap.csv") && m.contains("3 configurations") && m.contains("4 modes"),
        "{m}"
    );
    // More modes than points likewise.
    let path = file(&dir, "narrow.csv", "a,x0,x1\n1,1,2\n2,2,3\n3,0,1\n4,5,1\n");
    let s = read_snapshots(&path, &params("a")).unwrap();
    let m = decompose(&s, &opts).unwrap_err().to_string();
    assert!(m.contains("narrow.csv") && m.contains("2 points"), "{m}");
    // A single configuration cannot be decomposed (m − 1 = 0).
    let path = file(&dir, "one.csv", "a,x0,x1\n1,1,2\n");
    let s = read_snapshots(&path, &params("a")).unwrap();
    let m = decompose(&s, &PodOptions::default())
        .unwrap_err()
        .to_string();
    assert!(m.contains("one.csv") && m.contains("at least 2"), "{m}");
}

#[test]
fn repeated_configurations_are_refused_with_both_lines() {
    let dir = tempfile::tempdir().unwrap();
    let path = file(&dir, "snap.csv", "a,b,x0,x1\n1,0,1,2\n2,0,2,3\n1,0,0,1\n");
    let s = read_snapshots(&path, &params("a,b")).unwrap();
    let m = decompose(&s, &PodOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("snap.csv") && m.contains("line 2 and line 4") && m.contains("a = 1, b = 0"),
        "{m}"
    );
}

#[test]
fn parameter_flags_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let path = file(&dir, "snap.csv", "a,x0\n1,2\n");
    let m = read_snapshots(&path, &params("a,a"))
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("--params") && m.contains("'a' is given twice"),
        "{m}"
    );
    let missing = read_snapshots(&dir.path().join("absent.csv"), &params("a"))
        .unwrap_err()
        .to_string();
    assert!(missing.contains("absent.csv"), "{missing}");
}

#[test]
fn line_numbers_count_comments_blank_lines_and_crlf() {
    // The error must point at the line an editor shows: comments and blank lines count.
    let m = refusal(
        "# comment\r\n\r\na,x0\r\n1,2\r\n# between\r\n\r\n2,x\r\n",
        "a",
    );
    assert!(m.contains(":7:") && m.contains("'x'"), "{m}");
    let q = refusal("a,x0\n1,\"unterminated\n", "a");
    assert!(q.contains(":2:") && q.contains("unterminated quote"), "{q}");
    let after = refusal("a,x0\n1,\"2\"3\n", "a");
    assert!(
        after.contains(":2:") && after.contains("after the closing quote"),
        "{after}"
    );
}

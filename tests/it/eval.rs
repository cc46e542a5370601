//! `coalition evaluate --quick`: it writes the report and every figure, and the
//! numbers in the report's tables are the ones in the raw files.
use coalition::eval::raw::RawData;
use coalition::eval::tables::{self, all_configs, Table};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A Markdown table of the report: header and rows, by its marker id.
fn parse_tables(md: &str) -> HashMap<String, (Vec<String>, Vec<Vec<String>>)> {
    let mut out = HashMap::new();
    let lines: Vec<&str> = md.lines().collect();
    let split = |l: &str| -> Vec<String> {
        let inner = l.trim().trim_start_matches('|').trim_end_matches('|');
        inner
            .split(" | ")
            .map(|c| c.trim().replace("\\|", "|"))
            .collect()
    };
    let mut i = 0;
    while i < lines.len() {
        if let Some(id) = lines[i]
            .strip_prefix("<!-- table: ")
            .and_then(|r| r.strip_suffix(" -->"))
        {
            let mut j = i + 1;
            while j < lines.len() && !lines[j].starts_with('|') {
                j += 1;
            }
            let header = split(lines[j]);
            j += 2; // header and separator
            let mut rows = Vec::new();
            while j < lines.len() && lines[j].starts_with('|') {
                rows.push(split(lines[j]));
                j += 1;
            }
            out.insert(id.to_string(), (header, rows));
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

/// A CSV file as maps from column name to field (no quoted fields in the files
/// read here).
fn read_csv(path: &Path) -> Vec<HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), header.len(), "{}: {l}", path.display());
            header
                .iter()
                .cloned()
                .zip(f.iter().map(|s| s.to_string()))
                .collect()
        })
        .collect()
}

/// The numbers of a `median [min, max] (k/n)` cell, with the half-unit of the last
/// printed digit of each.
fn cell_numbers(cell: &str) -> Vec<(f64, f64)> {
    let cleaned = cell.split(" (").next().unwrap_or("");
    cleaned
        .split(['[', ']', ',', ' '])
        .filter(|s| !s.is_empty())
        .map(|s| {
            let decimals = s.split('.').nth(1).map_or(0, str::len) as i32;
            (
                s.parse::<f64>().unwrap(),
                0.5 * 10f64.powi(-decimals) + 1e-12,
            )
        })
        .collect()
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// Checks that a cell shows the median, min and max of `values` (the present
/// ones), and `n/a` when none is present.
fn check_cell(what: &str, cell: &str, values: &[Option<f64>]) {
    let mut present: Vec<f64> = values.iter().flatten().copied().collect();
    if present.is_empty() {
        assert_eq!(cell, "n/a", "{what}");
        return;
    }
    let nums = cell_numbers(cell);
    let min = present.iter().copied().fold(f64::INFINITY, f64::min);
    let max = present.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let med = median(&mut present);
    let want: Vec<f64> = if present.len() == 1 {
        vec![med]
    } else {
        vec![med, min, max]
    };
    assert_eq!(nums.len(), want.len(), "{what}: cell {cell:?} vs {want:?}");
    for ((got, tol), w) in nums.iter().zip(&want) {
        assert!(
            (got - w).abs() <= *tol,
            "{what}: cell {cell:?} vs raw {want:?}"
        );
    }
    if present.len() < values.len() {
        assert!(
            cell.ends_with(&format!("({}/{})", present.len(), values.len())),
            "{what}: {cell}"
        );
    }
}

fn opt(f: &str) -> Option<f64> {
    (!f.is_empty()).then(|| f.parse::<f64>().unwrap())
}

fn config_id(label: &str) -> String {
    all_configs()
        .into_iter()
        .find(|c| c.label == label)
        .map(|c| c.id)
        .unwrap_or_else(|| panic!("unknown label {label}"))
}

fn column(t: &(Vec<String>, Vec<Vec<String>>), name: &str) -> usize {
    t.0.iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {:?}", t.0))
}

#[test]
fn quick_evaluation_writes_a_consistent_report() {
    let out: PathBuf = Path::new(env!("CARGO_TARGET_TMPDIR")).join("eval-quick");
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_coalition"))
        .args(["evaluate", "--quick", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "evaluate failed: {stderr}");
    assert!(
        stderr.contains("[evaluate") && stderr.contains("done:"),
        "no progress on stderr: {stderr}"
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("report.md"));

    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    let raw: RawData =
        serde_json::from_str(&std::fs::read_to_string(out.join("raw/raw.json")).unwrap()).unwrap();
    assert!(!raw.runs.is_empty() && !raw.metrics.is_empty() && !raw.coverage.is_empty());

    // The tables of the report are exactly those rebuilt from raw.json, and those
    // of tables.json.
    let rebuilt = tables::build(&raw);
    let stored: Vec<Table> =
        serde_json::from_str(&std::fs::read_to_string(out.join("raw/tables.json")).unwrap())
            .unwrap();
    assert_eq!(
        stored, rebuilt,
        "tables.json differs from the tables rebuilt from raw.json"
    );
    let md = parse_tables(&report);
    assert_eq!(
        md.len(),
        rebuilt.len(),
        "tables in the report: {:?}",
        md.keys().collect::<Vec<_>>()
    );
    for t in &rebuilt {
        let (header, rows) = md
            .get(&t.id)
            .unwrap_or_else(|| panic!("table {} missing from the report", t.id));
        assert_eq!(header, &t.header, "table {}", t.id);
        assert_eq!(rows, &t.rows, "table {}", t.id);
        assert!(!rows.is_empty(), "table {} is empty", t.id);
    }
    for id in [
        "seeds",
        "table2",
        "table2_sc",
        "table3",
        "exact",
        "exact_metrics",
        "quality",
        "long",
        "convergence",
        "fig1_hv",
        "fig2",
        "fig3",
        "fig4",
        "claims",
        "regret_task",
        "regret_subtasks",
        "staffing",
        "quality_subtasks",
    ] {
        assert!(md.contains_key(id), "table {id} missing");
    }
    assert!(md.keys().any(|k| k.starts_with("table3_sc_")));
    let quality_md = std::fs::read_to_string(out.join("quality.md")).unwrap();
    assert!(quality_md.contains(
        &rebuilt
            .iter()
            .find(|t| t.id == "quality")
            .unwrap()
            .markdown()
    ));

    assert!(quality_md.contains("<!-- table: regret_task -->"));
    check_regret(&out, &md);

    // Independently of the library's aggregation: the cells against the CSV files.
    let metrics = read_csv(&out.join("raw/metrics.csv"));
    let runs = read_csv(&out.join("raw/runs.csv"));
    let mut checked = 0;
    let q = &md["quality"];
    for row in &q.1 {
        let robots = row[0].split(' ').next().unwrap().to_string();
        let cfg = config_id(&row[1]);
        for (col, field) in [
            ("Hypervolume (union)", "hypervolume"),
            ("Error ratio (union)", "error_ratio"),
        ] {
            let v: Vec<Option<f64>> = metrics
                .iter()
                .filter(|m| {
                    m["experiment"] == "quality"
                        && m["reference"] == "union"
                        && m["robots"] == robots
                        && m["config"] == cfg
                })
                .map(|m| opt(&m[field]))
                .collect();
            assert!(!v.is_empty());
            check_cell(
                &format!("quality {robots} {cfg} {col}"),
                &row[column(q, col)],
                &v,
            );
            checked += 1;
        }
    }
    let t2 = &md["table2"];
    for row in &t2.1 {
        let cfg = config_id(&row[0]);
        for (col, field) in [
            ("Error ratio", "error_ratio"),
            ("Hypervolume", "hypervolume"),
            ("Spacing", "spacing"),
        ] {
            let v: Vec<Option<f64>> = metrics
                .iter()
                .filter(|m| {
                    m["experiment"] == "small" && m["reference"] == "true" && m["config"] == cfg
                })
                .map(|m| opt(&m[field]))
                .collect();
            check_cell(&format!("table2 {cfg} {col}"), &row[column(t2, col)], &v);
            checked += 1;
        }
    }
    let t3 = &md["table3"];
    for row in &t3.1 {
        let (robots, cfg) = (row[0].clone(), config_id(&row[1]));
        let v: Vec<Option<f64>> = metrics
            .iter()
            .filter(|m| {
                m["experiment"] == "quality"
                    && m["reference"] == "union"
                    && m["robots"] == robots
                    && m["config"] == cfg
            })
            .map(|m| opt(&m["error_ratio"]))
            .collect();
        check_cell(
            &format!("table3 {robots} {cfg}"),
            &row[column(t3, "Error ratio (union)")],
            &v,
        );
        checked += 1;
    }
    let f2 = &md["fig2"];
    for row in &f2.1 {
        let cfg = config_id(&row[0]);
        for (k, h) in f2.0.iter().enumerate().skip(1) {
            let robots = h.split(' ').next().unwrap();
            let v: Vec<Option<f64>> = runs
                .iter()
                .filter(|r| {
                    r["experiment"] == "scaling" && r["robots"] == robots && r["config"] == cfg
                })
                .map(|r| opt(&r["seconds"]))
                .collect();
            assert!(!v.is_empty());
            check_cell(&format!("fig2 {robots} {cfg}"), &row[k], &v);
            checked += 1;
        }
    }
    let f3 = &md["fig3"];
    for row in &f3.1 {
        let (cfg, pop) = (config_id(&row[0]), row[1].clone());
        let v: Vec<Option<f64>> = runs
            .iter()
            .filter(|r| {
                r["experiment"] == "popsize" && r["population"] == pop && r["config"] == cfg
            })
            .map(|r| opt(&r["t_feasibility"]))
            .collect();
        check_cell(
            &format!("fig3 {pop} {cfg}"),
            &row[column(f3, "Feasibility check (s)")],
            &v,
        );
        checked += 1;
    }
    assert!(checked > 50, "only {checked} cells checked");

    // Every figure exists as SVG and PNG, is non-trivial and is shown in the report.
    let ids: Vec<&str> = raw.figures.iter().map(|f| f.id.as_str()).collect();
    for want in ["fig2", "fig3", "fig4", "convergence"] {
        assert!(ids.contains(&want), "figure {want} missing: {ids:?}");
    }
    assert_eq!(
        ids.iter().filter(|i| i.starts_with("fig1_")).count(),
        6,
        "{ids:?}"
    );
    for f in &raw.figures {
        assert_eq!(f.files.len(), 2);
        for rel in &f.files {
            let path = out.join(rel);
            let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            if rel.ends_with(".png") {
                assert!(
                    bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
                    "{rel} is not a PNG"
                );
                assert!(bytes.len() > 10_000, "{rel} is only {} bytes", bytes.len());
                assert!(
                    report.contains(&format!("]({rel})")),
                    "{rel} not shown in the report"
                );
            } else {
                let text = String::from_utf8_lossy(&bytes);
                assert!(text.contains("<svg"), "{rel} is not an SVG");
                assert!(bytes.len() > 5_000, "{rel} is only {} bytes", bytes.len());
                let first_word = f.title.split(':').next().unwrap_or("");
                assert!(text.contains(first_word), "{rel} lacks its title");
                assert!(
                    report.contains(rel.as_str()),
                    "{rel} not linked from the report"
                );
            }
        }
    }
}

/// The regret files: a ratio against an exact reference is at least 1 (single
/// objectives, or each objective against the exact extremes), every selection
/// of coverage `subtasks` staffs every sub-task, and the table's cells are the
/// CSV's ratios.
fn check_regret(out: &Path, md: &HashMap<String, (Vec<String>, Vec<Vec<String>>)>) {
    let regret = read_csv(&out.join("raw/regret.csv"));
    assert!(!regret.is_empty());
    let mut exact = 0;
    for r in &regret {
        let proven = r["reference"] == "exact extremes"
            || (r["reference"] == "exact front" && r["weights"] != "1-1-1");
        for k in ["ratio_time", "ratio_cost", "ratio_robots"] {
            if let (true, Some(v)) = (proven, opt(&r[k])) {
                assert!(v >= 1.0 - 1e-9, "{k} {v} in {r:?}");
                exact += 1;
            }
        }
    }
    assert!(exact > 0);
    let staffing = read_csv(&out.join("raw/staffing.csv"));
    assert!(staffing.iter().any(|s| s["coverage"] == "task"));
    let subtasks: Vec<_> = staffing
        .iter()
        .filter(|s| s["coverage"] == "subtasks")
        .collect();
    assert!(!subtasks.is_empty(), "no subtasks row in staffing.csv");
    for s in subtasks {
        assert_eq!(s["staffable"], "true", "{s:?}");
    }
    let t = &md["regret_task"];
    for row in &t.1 {
        let robots = row[0].split(' ').next().unwrap().to_string();
        let cfg = if row[2] == "nearest-first rule" {
            "nearest-first".to_string()
        } else {
            config_id(&row[2])
        };
        let v: Vec<Option<f64>> = regret
            .iter()
            .filter(|r| {
                r["coverage"] == "task"
                    && r["robots"] == robots
                    && r["config"] == cfg
                    && r["weights"] == "1-0-0"
            })
            .map(|r| opt(&r["ratio_time"]))
            .collect();
        assert!(!v.is_empty(), "{row:?}");
        check_cell(
            &format!("regret {robots} {cfg}"),
            &row[column(t, "Time, (1,0,0)")],
            &v,
        );
    }
}

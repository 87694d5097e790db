//! `phasefluid validate` and `phasefluid report`: the validation cases, and the report
//! of speed against error.

use std::{path::PathBuf, process::ExitCode};

use indicatif::{ProgressBar, ProgressStyle};
use phasefluid::{
    scene::FluidScene,
    validate::{self, Size},
};

pub(crate) fn validate_cmd(
    cases: Vec<String>,
    json: bool,
    small: bool,
    cells: Option<u32>,
    hard: bool,
) -> ExitCode {
    let group = if hard {
        validate::Group::Hard
    } else {
        validate::Group::Validation
    };
    let cases: Vec<String> = if cases.is_empty() {
        validate::case_names(group)
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        cases
    };
    let size = match (small, cells) {
        (true, _) => Size::Small,
        (false, Some(cells)) => Size::Sweep(validate::Sweep {
            cells,
            tolerance: None,
            cfl: None,
        }),
        (false, None) => Size::Full,
    };
    let mut ok = true;
    for c in cases {
        match validate::run_case(&c, size) {
            Ok(rep) => {
                for m in &rep.metrics {
                    ok &= m.pass;
                    if json {
                        println!("{}", serde_json::to_string(m).unwrap_or_default());
                    } else {
                        let tol = m
                            .tolerance
                            .map(|t| format!("{t:.3e}"))
                            .unwrap_or_else(|| "-".into());
                        println!(
                            "{:14} {:28} {:12.4e}  tol {:>10}  {}  [{}]",
                            m.case,
                            m.metric,
                            m.value,
                            tol,
                            if m.pass { "PASS" } else { "FAIL" },
                            m.source
                        );
                    }
                }
                if !json {
                    println!("  adapter: {}", rep.adapter);
                    for line in &rep.table {
                        println!("  {line}");
                    }
                }
            }
            Err(e) => {
                ok = false;
                eprintln!("{c}: error: {e}");
            }
        }
    }
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

/// Rewrite a report from one or more report.json files (adapter and commit of the first).
pub(crate) fn merge_reports(
    files: &[PathBuf],
    out: &std::path::Path,
    md: Option<&std::path::Path>,
) -> Result<(), String> {
    let (mut adapter, mut commit) = (String::new(), String::new());
    let (mut entries, mut cull) = (Vec::new(), Vec::new());
    for f in files {
        let (a, c, e, k) = validate::report::read_json(f)?;
        // runs made at several commits name them all
        if !commit.split(", ").any(|x| x == c) {
            if !commit.is_empty() {
                commit.push_str(", ");
            }
            commit.push_str(&c);
        }
        if adapter.is_empty() {
            adapter = a;
        } else if a != adapter && !e.is_empty() {
            return Err(format!(
                "{}: ran on {a}, the first file on {adapter}; merge runs of one adapter",
                f.display()
            ));
        }
        entries.extend(e);
        cull.extend(k);
    }
    validate::report::write(out, &entries, &cull, &adapter, &commit, md)?;
    println!("rewrote {} from {} report(s)", out.display(), files.len());
    Ok(())
}

pub(crate) fn report_cmd(
    out: PathBuf,
    quick: bool,
    only: Vec<String>,
    md: Option<PathBuf>,
    culling_only: bool,
    scenes: Vec<String>,
) -> Result<(), String> {
    use validate::{Group, report};
    for c in &only {
        if !validate::CASES.iter().any(|k| k.name == c) {
            return Err(format!("--case {c}: unknown case"));
        }
    }
    let mut plan = Vec::new();
    for c in validate::CASES
        .iter()
        .filter(|c| !culling_only && (only.is_empty() || only.iter().any(|o| o == c.name)))
    {
        let sizes = match c.group {
            Group::Validation => report::sweep(c.name, quick),
            Group::Hard if quick => vec![Size::Small],
            Group::Hard => vec![Size::Full],
        };
        for s in sizes {
            plan.push((c, s));
        }
    }
    let bar = ProgressBar::new(plan.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} {msg}")
            .map_err(|e| e.to_string())?,
    );
    let commit = std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    let adapter_of = |entries: &[report::Entry]| {
        entries
            .iter()
            .find(|e| !e.adapter.is_empty())
            .map(|e| e.adapter.clone())
            .unwrap_or_else(|| "unknown adapter".into())
    };
    let mut entries = Vec::new();
    for (c, size) in plan {
        bar.set_message(c.name.to_string());
        let e = report::Entry::new(c.name, c.group, size, (c.run)(size));
        // (println on a hidden bar, e.g. when piped, prints nothing; suspend always runs)
        let line = format!(
            "{:22} cells {:>5}  error {:>11}  {:>8.2} GPU ms/step  {}",
            e.case,
            e.cells
                .map(|n| n.to_string())
                .unwrap_or_else(|| "case".into()),
            e.error_value()
                .map(|v| format!("{v:.4e}"))
                .unwrap_or_else(|| "-".into()),
            e.timing.gpu_ms_per_step,
            if e.pass() { "pass" } else { "FAIL" }
        );
        bar.suspend(|| println!("{line}"));
        entries.push(e);
        // written after every run, so an interrupted report keeps what it measured
        report::write(&out, &entries, &[], &adapter_of(&entries), &commit, None)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    // culling: each shipped scene with and without skipping idle stages
    let mut cull = Vec::new();
    if only.is_empty() {
        let steps = if quick { 6 } else { 20 };
        let mut names: Vec<String> = std::fs::read_dir("assets/scenes")
            .map_err(|e| format!("assets/scenes: {e}"))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "ron"))
            .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
            .filter(|n| scenes.is_empty() || scenes.contains(n))
            .collect();
        names.sort();
        for s in &scenes {
            if !names.contains(s) {
                return Err(format!("--scene {s}: no assets/scenes/{s}.ron"));
            }
        }
        for name in &names {
            let path = PathBuf::from(format!("assets/scenes/{name}.ron"));
            let scene = FluidScene::from_file(&path).map_err(|e| e.to_string())?;
            match report::culling(name, &scene, steps) {
                Ok(c) => {
                    println!(
                        "culling {name:14} {:8.2} ms/step culled, {:8.2} all stages, skipped [{}], max dx {:.2e} m",
                        c.ms_culled,
                        c.ms_all,
                        c.skipped.join(", "),
                        c.max_position_diff
                    );
                    cull.push(c);
                }
                Err(e) => eprintln!("culling {name}: {e}"),
            }
        }
    }
    let adapter = adapter_of(&entries);
    report::write(&out, &entries, &cull, &adapter, &commit, md.as_deref())?;
    let failed = entries.iter().filter(|e| !e.pass()).count();
    println!(
        "{} runs on {adapter}, {failed} outside tolerance; wrote {}/report.md",
        entries.len(),
        out.display()
    );
    Ok(())
}

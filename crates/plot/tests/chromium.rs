//! The report opens in headless Chromium with no console messages (no errors, no blocked
//! requests) and every image loaded; a screenshot is written for a person to look at.
//!
//! Needs Debian's `chromium` (`apt-get install -y chromium`); set `CHROMIUM=/path/to/binary`
//! to use another. Without it the test fails, unless skipping was asked for explicitly with
//! `CIRCUITC_SKIP_CHROMIUM=1` (then it prints that it skipped and passes). The screenshots are
//! written to `$CIRCUITC_PLOT_SCREENSHOTS` if set, else beside the scratch report, and their
//! paths are printed (`cargo test -p circuitc-plot --test chromium -- --nocapture`).

mod common;

use circuitc_plot::write_report;
use common::*;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for name in ["chromium", "chromium-browser", "google-chrome", "google-chrome-stable"] {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

struct Output {
    stdout: String,
    stderr: String,
}

/// Runs headless Chromium on `url` with `extra` flags, killing it after two minutes.
fn run(bin: &Path, profile: &Path, url: &str, extra: &[String]) -> Output {
    let mut cmd = Command::new(bin);
    cmd.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--disable-extensions",
        "--disable-default-apps",
        "--hide-scrollbars",
        "--enable-logging=stderr",
        "--v=0",
    ])
    .arg(format!("--user-data-dir={}", profile.display()))
    .args(extra)
    .arg(url)
    .stdin(Stdio::null())
    .stdout(Stdio::piped())
    .stderr(Stdio::piped());
    let mut child = cmd.spawn().expect("start chromium");
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let t_out = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = out.read_to_string(&mut s);
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = err.read_to_string(&mut s);
        s
    });
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium did not finish within 120 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    Output { stdout: t_out.join().unwrap(), stderr: t_err.join().unwrap() }
}

/// Console messages Chromium logged for the page (`CONSOLE` lines on stderr).
fn console_lines(stderr: &str) -> Vec<String> {
    stderr
        .lines()
        .filter(|l| l.contains("CONSOLE") || l.contains("Refused to") || l.contains("Content Security Policy"))
        .map(String::from)
        .collect()
}

const CHECK_SCRIPT: &str = r#"<script>
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var broken = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); });
  var r = document.createElement('pre');
  r.id = 'img-check';
  r.textContent = 'IMGCHECK total=' + imgs.length + ' broken=' + broken.length +
    ' widths=' + imgs.map(function (i) { return i.naturalWidth; }).join(',');
  document.body.appendChild(r);
  console.log(r.textContent);
});
</script>"#;

fn check_in_chromium(bin: &Path, fixture_name: &str, figures: usize) {
    let dir = scratch(fixture_name, &format!("chromium_{fixture_name}"));
    let report = write_report(&dir, "0.0.0-chromium").unwrap();
    let html = std::fs::read_to_string(&report).unwrap();

    // 1. Every image loads. A copy of the page with a checking script (its policy amended to
    //    allow that one inline script) prints the result into the DOM and to the console.
    let check = dir.join("check.html");
    let amended = html.replacen("default-src 'none';", "default-src 'none'; script-src 'unsafe-inline';", 1).replacen(
        "</body>",
        &format!("{CHECK_SCRIPT}</body>"),
        1,
    );
    std::fs::write(&check, amended).unwrap();
    let profile = dir.join("chromium-profile");
    let out = run(bin, &profile, &format!("file://{}", check.display()), &["--virtual-time-budget=20000".into(), "--dump-dom".into()]);
    let marker = "<pre id=\"img-check\">";
    let line = out
        .stdout
        .split(marker)
        .nth(1)
        .and_then(|s| s.split("</pre>").next())
        .unwrap_or_else(|| panic!("no image check in the DOM; stderr:\n{}", out.stderr));
    assert!(line.contains(&format!("total={figures} ")), "{line}");
    assert!(line.contains("broken=0"), "{line}");
    // The checking script's own console line proves console messages reach stderr, so their
    // absence below means the report logged nothing.
    let logged = console_lines(&out.stderr);
    assert!(logged.iter().any(|l| l.contains("IMGCHECK total=")), "console capture does not work here; stderr:\n{}", out.stderr);
    let others: Vec<&String> = logged.iter().filter(|l| !l.contains("IMGCHECK total=")).collect();
    assert!(others.is_empty(), "console messages on the check page: {others:#?}");

    // 2. The report itself, unchanged: no console message at all (no error, no request blocked
    //    by its content security policy), and a screenshot.
    let shots = std::env::var_os("CIRCUITC_PLOT_SCREENSHOTS").map(PathBuf::from).unwrap_or_else(|| dir.clone());
    std::fs::create_dir_all(&shots).unwrap();
    let shot = shots.join(format!("report_{fixture_name}.png"));
    let _ = std::fs::remove_file(&shot);
    let out = run(
        bin,
        &profile,
        &format!("file://{}", report.display()),
        &["--virtual-time-budget=20000".into(), "--window-size=1280,4800".into(), format!("--screenshot={}", shot.display())],
    );
    let logged = console_lines(&out.stderr);
    assert!(logged.is_empty(), "console messages from the report: {logged:#?}");
    let img =
        decode_png(&std::fs::read(&shot).unwrap_or_else(|e| panic!("no screenshot {} ({e}); stderr:\n{}", shot.display(), out.stderr)));
    assert_eq!((img.width, img.height), (1280, 4800));
    assert!(img.distinct_colours() > 200, "screenshot looks blank");
    // Tall enough to reach past the tables into several figures: at 2400 px the first figure's
    // top was all of colour a study report showed, and the fraction sat near the threshold.
    let colour = img.colour_fraction();
    assert!(colour > 0.002, "screenshot shows no figure (coloured fraction {colour:.4})");
    println!("coloured fraction of the {fixture_name} report screenshot: {colour:.4}");
    println!("screenshot of the {fixture_name} report: {}", shot.display());
}

/// Whether the user asked to skip the Chromium check (`CIRCUITC_SKIP_CHROMIUM=1`); any other
/// value, or none, means the check must run.
fn skip_requested() -> bool {
    std::env::var("CIRCUITC_SKIP_CHROMIUM").is_ok_and(|v| v == "1")
}

#[test]
fn report_opens_in_headless_chromium_with_all_images_and_no_console_errors() {
    if skip_requested() {
        eprintln!("skipping the Chromium report check: CIRCUITC_SKIP_CHROMIUM=1");
        return;
    }
    // A missing browser is a failure, not a pass: otherwise a machine without Chromium would
    // report the report as checked.
    let bin = chromium().unwrap_or_else(|| {
        panic!(
            "chromium not found on PATH: install it (`apt-get install -y chromium`, or ./setup.sh), \
             set CHROMIUM=/path/to/binary, or skip this check explicitly with CIRCUITC_SKIP_CHROMIUM=1"
        )
    });
    check_in_chromium(&bin, "study", 11);
    check_in_chromium(&bin, "run", 3);
}

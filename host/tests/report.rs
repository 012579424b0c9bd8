//! `mdrone report` on a tiny split: every file is produced and parses, and the tables agree
//! with the evaluation's. The R4F column is filled from a `mdrone-fwsim report --csv` file
//! given with `--fwsim` (firmware-sim/tests checks that `mdrone-fwsim` writes what this reads).

use std::process::Command;

#[test]
fn report_on_a_tiny_split_writes_every_file() {
    let tmp = tempfile::tempdir().unwrap();
    let (ev, rep) = (tmp.path().join("ev"), tmp.path().join("rep"));
    let fwsim = tmp.path().join("fwsim.csv");
    std::fs::write(
        &fwsim,
        format!(
            "# mdrone-fwsim test input\n{}\nfft3d,21,18314955,19121188,200000000,21\n",
            mdrone::report::timing::FWSIM_CSV_HEADER
        ),
    )
    .unwrap();
    let run = |rep: &std::path::Path| {
        let o = Command::new(env!("CARGO_BIN_EXE_mdrone"))
            .args([
                "report",
                "--sequences",
                "10",
                "--seconds",
                "2",
                "--methods",
                "fft3d,net",
                "--timing-s",
                "0.05",
                "--timing-frames",
                "3",
                "--generalisation-seconds",
                "1",
            ])
            .arg("--fwsim")
            .arg(&fwsim)
            .arg("--out")
            .arg(&ev)
            .arg("--report-out")
            .arg(rep)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&rep);
    // A rerun (now from the stored per-frame results) writes the same figures to the last
    // digit; only Table III's host times are measured afresh.
    let again = tmp.path().join("again");
    run(&again);
    for n in [
        "table.md",
        "table.csv",
        "cdf.csv",
        "distance.csv",
        "generalisation.csv",
        "board.md",
        "cdf.svg",
        "trajectory_network.svg",
        "ablation.svg",
        "multi.md",
        "multi_trajectory.svg",
    ] {
        let (a, b) = (rep.join(n), again.join(n));
        assert_eq!(
            std::fs::read_to_string(&a).unwrap(),
            std::fs::read_to_string(&b).unwrap(),
            "{n} differs on a rerun"
        );
    }
    let read =
        |n: &str| std::fs::read_to_string(rep.join(n)).unwrap_or_else(|e| panic!("{n}: {e}"));
    // The multi-drone section: the test split's flight with two or three drones, each method's
    // CLEAR MOT and OSPA and its per-drone errors, the figure, all in the page.
    let multi = read("multi.md");
    for want in [
        "Point cloud",
        "3D FFT",
        "Learned",
        "MOTA",
        "OSPA",
        "drone 2",
        "multi_trajectory.svg",
    ] {
        assert!(multi.contains(want), "{want} missing:\n{multi}");
    }
    assert!(read("README.md").contains("## Several drones at once"));
    // Eight rows: 3D FFT and the network, in Q15 / int8 and f32, each with and without the
    // tracker.
    let table = read("table.csv");
    let rows: Vec<&str> = table.lines().skip(1).collect();
    assert_eq!(rows.len(), 8, "{table}");
    for r in &rows {
        let f: Vec<&str> = r.split(',').collect();
        assert_eq!(f.len(), 12, "{r}");
        let frames: usize = f[3].parse().unwrap();
        assert!(frames > 0, "{r}");
        let mean: f64 = f[5].parse().unwrap();
        assert!(mean.is_finite() && mean > 0.0, "{r}");
    }
    let md = read("table.md");
    assert!(md.contains("3D FFT + tracker") && md.contains("Network (f32) + tracker"));
    // CDF: 101 points a row, errors rising.
    let cdf = read("cdf.csv");
    assert_eq!(cdf.lines().count(), 1 + 8 * 101);
    for row in ["3D FFT", "Network + tracker"] {
        let e: Vec<f64> = cdf
            .lines()
            .filter(|l| l.starts_with(&format!("{row},")))
            .map(|l| l.rsplit(',').next().unwrap().parse().unwrap())
            .collect();
        assert_eq!(e.len(), 101);
        assert!(e.windows(2).all(|w| w[0] <= w[1]), "{row}: {e:?}");
    }
    // The figure draws the product rows, the tracker's dashed: four curves, no f32 one (the
    // f32 rows are in the CSV).
    assert!(cdf.contains("Network (f32),"));
    let svg = read("cdf.svg");
    assert!(!svg.contains("(f32)"), "an f32 curve in the CDF figure");
    for row in [
        "3D FFT (p90",
        "3D FFT + tracker (p90",
        "Network (p90",
        "Network + tracker (p90",
    ] {
        assert!(svg.contains(row), "{row} missing from the CDF figure");
    }
    // Distance bins of 0.1 m whose frame counts add up to the table's.
    let dist = read("distance.csv");
    let n3d: usize = dist
        .lines()
        .filter(|l| l.starts_with("3D FFT,"))
        .map(|l| l.split(',').nth(3).unwrap().parse::<usize>().unwrap())
        .sum();
    let t3d: usize = rows
        .iter()
        .find(|r| r.starts_with("fft3d,q15,0,"))
        .map(|r| r.split(',').nth(3).unwrap().parse().unwrap())
        .unwrap();
    assert_eq!(n3d, t3d);
    for l in dist.lines().skip(1) {
        let f: Vec<f64> = l.split(',').skip(1).map(|v| v.parse().unwrap()).collect();
        assert!((f[1] - f[0] - 0.1).abs() < 1e-9, "{l}");
    }
    // The boards' share: a row per Table II row, the offset-removed mean no larger than
    // it by more than noise, in the README too.
    let board = read("board.md");
    let rows_of = |text: &str, cols: usize| -> Vec<(String, Vec<f64>)> {
        text.lines()
            .filter(|l| l.starts_with("| ") && !l.starts_with("| variant"))
            .map(|l| {
                let f: Vec<&str> = l.split('|').map(str::trim).collect();
                let v = f[2..2 + cols]
                    .iter()
                    .map(|v| v.trim_end_matches('%').trim().parse().unwrap())
                    .collect();
                (f[1].to_string(), v)
            })
            .collect()
    };
    // Radar frame, registered, true offset removed; then the registration's own table.
    let (offsets, registration) = board
        .split_once("Registration to the room")
        .expect("the report registers its flights");
    let brows = rows_of(offsets, 3);
    assert_eq!(brows.len(), 8, "{board}");
    assert!(
        brows.iter().all(|(_, r)| r.iter().all(|&v| v > 0.0)),
        "{board}"
    );
    // The registered column is Table II's mean.
    let table_rows = rows_of(md.split_once("|---").unwrap().1, 1);
    for (label, r) in &brows {
        let (_, t) = table_rows.iter().find(|(l, _)| l == label).unwrap();
        assert!((r[1] - t[0]).abs() < 0.006, "{label}: {board}\n{md}");
    }
    // One registration per estimator (without the tracker), fitted on the flight.
    let regs = rows_of(registration, 3);
    assert_eq!(regs.len(), 4, "{board}");
    assert!(
        regs.iter().all(|(_, r)| r[1] >= 1.0 && r[2] == 0.0),
        "{board}"
    );
    assert!(
        board.contains("boresight offsets") && board.contains("over 1 flights"),
        "{board}"
    );
    // Every figure is an SVG document, and the README shows each one.
    let readme = read("README.md");
    assert!(
        readme.contains("seed 0x")
            && readme.contains("commit")
            && readme.contains("## The board's share of the error"),
        "{readme}"
    );
    let svgs: Vec<String> = std::fs::read_dir(&rep)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".svg"))
        .collect();
    // CDF, distance, a trajectory per method, the ablation, the multi-drone flight.
    assert_eq!(svgs.len(), 2 + 2 + 1 + 1, "{svgs:?}");
    assert!(
        svgs.contains(&"trajectory_3d_fft.svg".to_string()),
        "{svgs:?}"
    );
    for n in &svgs {
        let s = read(n);
        assert!(
            s.starts_with("<svg") && s.trim_end().ends_with("</svg>"),
            "{n}"
        );
        assert!(
            s.contains("<polyline") || s.contains("<path"),
            "{n} draws nothing"
        );
        assert!(readme.contains(&format!("]({n})")), "{n} not in the README");
    }
    // Table III: the simulator, the preprocessing and the 4 untracked rows, each timed; the
    // R4F figures where the fwsim CSV has the method, the paper's time beside each product row.
    let timing = read("timing.csv");
    let t: Vec<Vec<&str>> = timing
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(t.len(), 6, "{timing}");
    for r in &t {
        assert_eq!(r.len(), 15, "{r:?}");
        let (ms, lo, hi): (f64, f64, f64) = (
            r[2].parse().unwrap(),
            r[3].parse().unwrap(),
            r[4].parse().unwrap(),
        );
        assert!(ms > 0.0 && lo <= ms && ms <= hi, "{r:?}");
        assert!(r[6].parse::<usize>().unwrap() >= 10, "samples {r:?}");
    }
    let fft3d = t.iter().find(|r| r[0] == "3D FFT").unwrap();
    assert_eq!(fft3d[8], "18314955");
    assert_eq!(fft3d[10], "91.575");
    assert_eq!(fft3d[14], "123");
    let net = t.iter().find(|r| r[0] == "Network").unwrap();
    assert_eq!(
        (net[8], net[14]),
        ("", "43"),
        "no R4F figures given for the network"
    );
    let f32 = t.iter().find(|r| r[0] == "3D FFT (f32)").unwrap();
    assert_eq!(
        (f32[8], f32[14]),
        ("", ""),
        "the firmware runs Q15, not f32"
    );
    assert!(read("timing.md").contains("mdrone-fwsim test input"));
    assert!(readme.contains("## Table III") && readme.contains("Simulator frame"));
    // The ablation: the shipped run's six paper variants, then the learned estimator's rows.
    let abl = read("ablation.csv");
    let (_, rows) = mdrone::net::ablation::parse_csv(&abl).unwrap();
    let paper = mdrone::net::ablation::VARIANTS.len();
    assert!(rows.len() > paper);
    assert!(rows[paper..].iter().all(|r| r.name.starts_with("Learned")));
    // The generalisation table: every held-out condition and the nominal one, for each of the
    // default methods the split was evaluated with, each row scored.
    let g = read("generalisation.csv");
    let g: Vec<Vec<&str>> = g.lines().skip(1).map(|l| l.split(',').collect()).collect();
    let conditions = [
        "nominal",
        "drone",
        "hall",
        "multipath",
        "snr",
        "drift",
        "person",
    ];
    let methods = ["fft3d", "music3d", "net", "learned"];
    assert_eq!(g.len(), conditions.len() * methods.len(), "{g:?}");
    for c in conditions {
        for m in methods {
            let r = g
                .iter()
                .find(|r| r[0] == c && r[1] == m)
                .unwrap_or_else(|| panic!("{c} {m}"));
            let (frames, mean, tracked): (usize, f64, f64) = (
                r[3].parse().unwrap(),
                r[5].parse().unwrap(),
                r[7].parse().unwrap(),
            );
            assert!(
                frames > 0 && mean.is_finite() && tracked.is_finite(),
                "{r:?}"
            );
        }
    }
    assert!(readme.contains("## Generalisation"));
    // The same as one HTML page: every figure, every table.
    let html = read("index.html");
    for n in &svgs {
        assert!(
            html.contains(&format!("<img src=\"{n}\"")),
            "{n} not in index.html"
        );
    }
    assert_eq!(
        html.matches("<table>").count(),
        readme.lines().filter(|l| l.starts_with("|---")).count(),
        "one HTML table per Markdown table"
    );
}

//! Figures: the generic figure functions (line chart with an envelope band, heat map with an
//! outline, histogram), and `flexsweep plot` / `run --plot` on a grid sweep (a short-horizon copy
//! of sweeps/gains_k1_k3.toml) and on a small random sweep. CPU backend, short horizons.

mod figcheck;

use figcheck::{assert_png, assert_svg, read_csv};
use flexsweep::plot::{
    color, ColorMap, Figure, HeatMap, Histogram, LineChart, Panel, Scale, Series,
};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn flexsweep(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexsweep"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(args: &[&str]) -> String {
    let o = flexsweep(args);
    assert!(
        o.status.success(),
        "flexsweep {args:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Writes a copy of a sweep file with a shorter horizon and extra `[sweep]` lines.
fn sweep_copy(dir: &Path, src: &str, horizon_s: f64, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(src)).unwrap();
    assert!(text.contains("horizon_s = 200.0"));
    let text = text
        .replace("horizon_s = 200.0", &format!("horizon_s = {horizon_s:?}"))
        .replace("[sweep]\n", &format!("[sweep]\n{extra}\n"));
    let path = dir.join(Path::new(src).file_name().unwrap());
    std::fs::write(&path, text).unwrap();
    path
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn figure_functions_write_png_and_svg_of_the_stated_size() {
    let tmp = tempfile::tempdir().unwrap();
    let t: Vec<f64> = (0..=400).map(|k| k as f64 * 0.5).collect();
    let rho: Vec<(f64, f64)> = t
        .iter()
        .map(|&t| (t, 0.58 * (-0.05 * t).exp() + 0.02))
        .collect();
    let e: Vec<(f64, f64)> = t
        .iter()
        .map(|&t| (t, -0.5 * (-0.06 * t).exp() * (0.1 * t).cos()))
        .collect();
    let line = LineChart::new("e(t) in ±ρ(t)", "time t (s)", "tracking error e (rad)")
        .with_envelope(&rho)
        .with_series(Series::line("e(t)", e, color::BLUE));
    let cells: Vec<Vec<Option<f64>>> = (0..3)
        .map(|iy| {
            (0..4)
                .map(|ix| {
                    if ix == 3 && iy == 0 {
                        None
                    } else {
                        Some(0.8 + 0.1 * (ix + iy) as f64)
                    }
                })
                .collect()
        })
        .collect();
    let heat = HeatMap {
        title: "a heat map".into(),
        x_label: "k1 (N m/rad)".into(),
        y_label: "k3 (N m s/rad)".into(),
        z_label: "max |e|/ρ (–)".into(),
        x_edges: vec![0.0, 1.0, 2.0, 3.0, 4.0],
        y_edges: vec![10.0, 20.0, 40.0, 80.0],
        x_scale: Scale::Linear,
        y_scale: Scale::Log,
        z: cells.clone(),
        color_map: ColorMap::Viridis,
        z_scale: Scale::Linear,
        z_range: None,
        outline: Some(
            cells
                .iter()
                .map(|r| {
                    r.iter()
                        .map(|v| v.map(|v| v < 1.0).unwrap_or(false))
                        .collect()
                })
                .collect(),
        ),
        outline_label: Some("outlined: feasible".into()),
        annotate: true,
        x_ticks: Some(vec![0.5, 1.5, 2.5, 3.5]),
        y_ticks: None,
        marks: Vec::new(),
    };
    let hist = Histogram::new(
        "a histogram",
        "max |e|/ρ (–)",
        (0..200).map(|k| 0.8 + 0.002 * k as f64).collect(),
    )
    .with_marker(1.0, "|e| = ρ");
    let fig = Figure::grid(
        "three panels",
        2,
        vec![Panel::Line(line), Panel::Heat(heat), Panel::Hist(hist)],
    );
    assert_eq!(fig.size(), (2 * 760, 2 * 500 + 44));
    let w = fig.save(tmp.path(), "three").unwrap();
    assert_eq!(w.size, fig.size());
    assert_png(&w.png, fig.size());
    // Cell annotations (3 significant digits, "–" for no value), the outline legend, the ticks.
    assert_svg(
        &w.svg,
        fig.size(),
        10_000,
        &[
            "three panels",
            "±ρ(t)",
            "0.800",
            "1.30",
            "–",
            "outlined: feasible",
            "|e| = ρ",
            "n = 200",
            "3.5",
            "k3 (N m s/rad)",
        ],
    );
    // One panel on its own: the default size.
    let one = Figure::single(Panel::Line(LineChart::new("empty", "x (m)", "y (m)")))
        .save(tmp.path(), "empty")
        .unwrap();
    assert_png(&one.png, (760, 500));
}

#[test]
fn run_plot_draws_a_heat_map_over_the_grid_with_the_feasible_cells_outlined() {
    let tmp = tempfile::tempdir().unwrap();
    let file = sweep_copy(
        tmp.path(),
        "sweeps/gains_k1_k3.toml",
        30.0,
        "trajectories = [0, 47]",
    );
    let dir = tmp.path().join("gains");
    let stdout = ok(&[
        "run",
        s(&file),
        "--out",
        s(&dir),
        "--backend",
        "cpu",
        "--quiet",
        "--plot",
    ]);
    assert!(
        stdout.contains("grid: law.k1 x law.k3 (8 x 6 values)"),
        "{stdout}"
    );
    let plots = dir.join("plots");
    // The number of feasible cells, from metrics.csv, is the one the figure states.
    let (h, rows) = read_csv(&dir.join("metrics.csv"));
    let c = |n: &str| h.iter().position(|x| x == n).unwrap();
    let feasible = rows
        .iter()
        .filter(|r| r[c("first_violation_s")].is_empty() && r[c("diverged")] == "0")
        .count();
    assert_png(&plots.join("heatmap-max_e_over_rho.png"), (980, 640));
    let svg = assert_svg(
        &plots.join("heatmap-max_e_over_rho.svg"),
        (980, 640),
        20_000,
        &[
            "k1 (N m/rad)",
            "k3 (N m s/rad)",
            "max |e|/ρ (–)",
            &format!("({feasible} of 48 cells)"),
        ],
    );
    // Every cell is drawn with its value (3 significant digits) at the axis values.
    for r in &rows {
        let v: f64 = r[c("max_e_over_rho")].parse().unwrap();
        let txt = if v < 1.0 {
            format!("{v:.3}")
        } else if v < 10.0 {
            format!("{v:.2}")
        } else if v < 100.0 {
            format!("{v:.1}")
        } else {
            format!("{v:.0}")
        };
        assert!(
            svg.contains(&format!(">\n{txt}\n<")) || svg.contains(&format!(">{txt}<")),
            "cell value {txt} not drawn"
        );
    }
    for k1 in ["5", "10", "40"] {
        assert!(svg.contains(&format!("\n{k1}\n")), "tick {k1} missing");
    }
    // The two selected trajectories: theta, e in its envelope, e/rho, tip, torque and force,
    // titled with the run's tier and values.
    for id in [0, 47] {
        assert_trajectory_figure(
            &plots.join(format!("trajectory-instance-{id}.png")),
            &plots.join(format!("trajectory-instance-{id}.svg")),
            &[
                "±ρ(t)",
                "θ_d",
                "e(t)/ρ(t)",
                "|e|/ρ = ",
                "tip deflection w(l, t) (m)",
                "hub torque τ (N m)",
                &format!("instance {id}, law ppc, kernel tier (cpu, f64)"),
                "plant: l = ",
            ],
        );
    }
    let index = std::fs::read_to_string(plots.join("index.md")).unwrap();
    assert!(
        index.contains("(heatmap-max_e_over_rho.png)")
            && index.contains("(trajectory-instance-47.png)")
    );
    // Issue 27, item 6: index.md says what each figure shows, with units.
    assert!(
        index.contains("max |e|/ρ (–) over the two grid axes")
            && index.contains("ring: the best feasible cell")
            && index.contains("tip deflection w(l, t) (m)")
            && index.contains("Vector: [trajectory-instance-0.svg](trajectory-instance-0.svg)"),
        "{index}"
    );
    assert!(
        !plots.join("histograms.png").exists(),
        "a grid has no random draws"
    );

    // `flexsweep plot` on the same folder, another metric, another folder.
    let other = tmp.path().join("other");
    let out = ok(&[
        "plot",
        s(&dir),
        "--metric",
        "settling_time_s",
        "--out",
        s(&other),
        "--max-trajectories",
        "1",
    ]);
    assert!(out.contains("trajectories: 1 of 2 drawn"), "{out}");
    assert_png(&other.join("heatmap-settling_time_s.png"), (980, 640));
    assert_svg(
        &other.join("heatmap-settling_time_s.svg"),
        (980, 640),
        20_000,
        &["settling time, |e| ≤ tol (s)"],
    );
    assert!(
        other.join("trajectory-instance-0.png").exists()
            && !other.join("trajectory-instance-47.png").exists()
    );
}

#[test]
fn plot_draws_histograms_of_a_random_sweep() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("mc.toml");
    std::fs::write(
        &file,
        "[sweep]\nname = \"mc\"\nseed = 3\ntrajectories = [2]\n\n[base]\ncase = 1\nlaw = \"ppc\"\n\n[numerics]\nhorizon_s = 10.0\n\n\
         [random]\nsamples = 40\n\"plant.l\" = { uniform = [4.0, 6.0] }\n\"plant.ih\" = { log_uniform = [250.0, 550.0] }\n",
    )
    .unwrap();
    let dir = tmp.path().join("mc");
    ok(&[
        "run",
        s(&file),
        "--out",
        s(&dir),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    let out = ok(&["plot", s(&dir)]);
    assert!(out.contains("random draws in plant.l, plant.ih"), "{out}");
    assert!(out.contains("no heat map"), "{out}");
    let plots = dir.join("plots");
    let (h, rows) = read_csv(&dir.join("metrics.csv"));
    let div = h.iter().position(|x| x == "diverged").unwrap();
    let shown = rows.iter().filter(|r| r[div] == "0").count();
    assert_png(&plots.join("histograms.png"), (3 * 760, 2 * 500 + 44));
    assert_svg(
        &plots.join("histograms.svg"),
        (3 * 760, 2 * 500 + 44),
        10_000,
        &[
            "Metrics over 40 instances (random: l, I_h)",
            &format!("n = {shown},"),
            "envelope boundary |e| = ρ",
            "instances",
            "max |τ| (N m)",
        ],
    );
    assert_trajectory_figure(
        &plots.join("trajectory-instance-2.png"),
        &plots.join("trajectory-instance-2.svg"),
        &["instance 2"],
    );
    // Each main metric against each drawn parameter: 3 metrics x 2 parameters.
    assert!(
        out.contains(
            "scatter: max_e_over_rho, settling_time_s, tau_max_nm against plant.l, plant.ih"
        ),
        "{out}"
    );
    assert_png(&plots.join("scatter.png"), (2 * 760, 3 * 500 + 44));
    assert_svg(
        &plots.join("scatter.svg"),
        (2 * 760, 3 * 500 + 44),
        10_000,
        &[
            "Metrics against the drawn parameters",
            "max |e|/ρ vs l",
            "inside the envelope",
        ],
    );
    assert_eq!(
        std::fs::read_dir(&plots)
            .unwrap()
            .filter(|e| e
                .as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "png"))
            .count(),
        3
    );
    // The panel size is the user's to choose; the trajectory title carries the gains with units.
    let small = tmp.path().join("small");
    ok(&[
        "plot",
        s(&dir),
        "--out",
        s(&small),
        "--figure-width",
        "500",
        "--figure-height",
        "320",
    ]);
    assert_png(&small.join("histograms.png"), (3 * 500, 2 * 320 + 44));
    assert_trajectory_figure(
        &plots.join("trajectory-instance-2.png"),
        &plots.join("trajectory-instance-2.svg"),
        &["k1 = 20 N m/rad", "k3 = 250 N m s/rad"],
    );
}

#[test]
fn plot_refuses_what_it_cannot_draw() {
    let tmp = tempfile::tempdir().unwrap();
    let o = flexsweep(&["plot", s(tmp.path())]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("metrics.csv"));
    std::fs::write(
        tmp.path().join("metrics.csv"),
        "instance,law,max_e_over_rho\n0,ppc,0.9\n",
    )
    .unwrap();
    let o = flexsweep(&["plot", s(tmp.path()), "--metric", "nonsense"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("unknown metric `nonsense`") && err.contains("max_e_over_rho"),
        "{err}"
    );
}

/// Every number drawn as a text of its own in an SVG (tick labels, cell values).
fn svg_numbers(svg: &str) -> Vec<f64> {
    svg.split('>')
        .filter_map(|t| t.split('<').next()?.trim().parse::<f64>().ok())
        .collect()
}

/// A trajectory figure: 3 x 2 panels of the default size under a title of 1-4 lines (44 px, then
/// 27 px a line: `plot::Figure::size`), as PNG and SVG with `texts`; returns the SVG.
fn assert_trajectory_figure(png: &Path, svg: &Path, texts: &[&str]) -> String {
    let size = figcheck::png_size(png);
    assert_eq!(size.0, 3 * 760, "{}: three panels across", png.display());
    assert!(
        (0..=3).any(|k| size.1 == 2 * 500 + 44 + 27 * k),
        "{}: height {} is not two panels under a title of 1-4 lines",
        png.display(),
        size.1
    );
    assert_png(png, size);
    assert_svg(svg, size, 20_000, texts)
}

/// Issue 27, item 1: the e/ρ panel marks the closest approach (0.99 at t = 7.5 s could not be
/// seen in e(t) beside ±ρ(t)), and the title names the plant, gains, envelope, delay, noise and
/// tier with units.
#[test]
fn trajectory_figure_marks_the_closest_approach_in_an_e_over_rho_panel() {
    use flexsweep::plot::trajectory::{figure, RunInfo};
    let tmp = tempfile::tempdir().unwrap();
    // rho = 0.5 rad; e/rho rises linearly to 0.99 at t = 7.5 s and falls back.
    let traj: Vec<[f64; 8]> = (0..=200)
        .map(|k| {
            let t = k as f64 * 0.1;
            let r = 0.99 * (1.0 - (t - 7.5).abs() / 12.5).max(0.0);
            [t, 0.1, 0.0, -0.5 * r, 0.5, 0.01, 1.0, 0.1]
        })
        .collect();
    let params: Vec<(String, f64)> = [
        ("plant.l", 5.0),
        ("law.k1", 20.0),
        ("envelope.rho_inf", 0.02),
        ("envelope.theta_d", 0.5),
        ("und.torque_delay_s", 0.1),
        ("und.noise_sine_amp", 0.001),
        ("und.noise_sine_freq", 0.1),
        ("und.noise_random_std", 0.0),
    ]
    .iter()
    .map(|&(k, v)| (k.to_string(), v))
    .collect();
    let info = RunInfo {
        name: "instance 3".into(),
        law: Some("ppc".into()),
        tier: Some("kernel tier (modal, cpu, f64)".into()),
        params,
        first_violation_s: None,
        max_e_over_rho: Some(0.9912),
        diverged: false,
    };
    let w = figure(&traj, &info).save(tmp.path(), "t").unwrap();
    let svg = assert_trajectory_figure(
        &w.png,
        &w.svg,
        &[
            "instance 3, law ppc, kernel tier (modal, cpu, f64): inside the envelope throughout (max |e|/ρ = 0.9912)",
            "e(t)/ρ(t): the envelope is |e/ρ|",
            "closest approach |e|/ρ = 0.99 at t = 7.5 s",
            "l = 5 m",
            "k1 = 20 N m/rad",
            "ρ∞ = 0.02 rad",
            "torque delay 0.1 s",
            "angle noise 0.001 sin(0.1 rad/s · t) rad",
            "tip force f (N)",
        ],
    );
    assert!(!svg.contains("first violation"), "nothing to mark");
    assert!(
        !svg.contains("y clipped"),
        "a run under control is not clipped"
    );
}

/// Issue 27, item 1: a run that leaves the envelope at t = 5 s and then diverges (e to 1e30):
/// the first violation is marked, the title says it diverged, and every axis is clipped to the
/// part under control (without the clipping the ticks reach 1e30).
#[test]
fn trajectory_figure_of_a_diverging_run_marks_the_violation_and_clips_the_axes() {
    use flexsweep::plot::trajectory::{figure, RunInfo};
    let tmp = tempfile::tempdir().unwrap();
    let traj: Vec<[f64; 8]> = (0..=120)
        .map(|k| {
            let t = k as f64 * 0.1;
            // |e|/rho = 1 at t = 5 s, 3 at t = 7.2 s (the clip: first sample beyond, 7.3 s), then
            // e = 1e30 from t = 9 s.
            let r = if t < 5.0 {
                0.2 * t
            } else {
                1.0 + 0.9 * (t - 5.0)
            };
            let e = if t < 9.0 { 0.1 * r } else { 1e30 };
            [t, e, e, e, 0.1, 0.01 * e, -e, 0.1 * e]
        })
        .collect();
    let info = RunInfo {
        name: "one run".into(),
        first_violation_s: Some(5.0),
        max_e_over_rho: Some(1e31),
        diverged: true,
        ..Default::default()
    };
    let w = figure(&traj, &info).save(tmp.path(), "d").unwrap();
    let svg = assert_trajectory_figure(
        &w.png,
        &w.svg,
        &[
            "one run: diverged (max |e|/ρ = 1e31)",
            "first violation, t = 5 s",
            "y clipped: the run diverges after t ≈ 7.3 s",
        ],
    );
    let top = svg_numbers(&svg)
        .into_iter()
        .fold(0.0, |m: f64, v| m.max(v.abs()));
    assert!(top < 100.0, "a tick at {top}: the axes are not clipped");
}

/// Issue 27, items 2 and 4: in the scatter, the instances that leave are crosses beside the
/// inside ones' dots, diverged runs and (settling time) unsettled runs are triangles along the top
/// instead of at their values (a diverged run's 4000 flattened every panel; an unsettled run's
/// settling time is the horizon, not a time); the settling-time histogram leaves unsettled runs
/// out and says how many.
#[test]
fn scatter_marks_leaving_diverged_and_unsettled_runs_apart() {
    let tmp = tempfile::tempdir().unwrap();
    // 12 random draws: 0-7 inside and settled, 8-9 leave, 10 never settles (settling time = the
    // 200 s horizon), 11 diverges (values in the thousands).
    let mut csv = String::from(
        "instance,law,plant.l,plant.ih,max_e_over_rho,first_violation_s,settling_time_s,settled,tau_max_nm,diverged\n",
    );
    for i in 0..12 {
        let l = 4.0 + 0.17 * i as f64 + 0.003 * (i * i) as f64;
        let ih = 300.0 + 13.0 * i as f64 + 0.7 * (i * i) as f64;
        let row = match i {
            0..=7 => format!("0.{},,{},1,{}", 80 + i, 40 + i, 10 + i),
            8 | 9 => format!("1.{i},20.5,{},1,{}", 60 + i, 12 + i),
            10 => "0.95,,200,0,15".to_string(),
            _ => "4000,3.1,2000,0,9000".to_string(),
        };
        csv.push_str(&format!("{i},ppc,{l},{ih},{row},{}\n", (i == 11) as u8));
    }
    std::fs::write(tmp.path().join("metrics.csv"), csv).unwrap();
    let out = ok(&["plot", s(tmp.path())]);
    assert!(out.contains("random draws in plant.l, plant.ih"), "{out}");
    let plots = tmp.path().join("plots");
    if let Some(keep) = std::env::var_os("FLEXSWEEP_KEEP_FIGURES") {
        let _ = std::fs::copy(
            plots.join("scatter.png"),
            Path::new(&keep).join("scatter.png"),
        );
    }
    let svg = assert_svg(
        &plots.join("scatter.svg"),
        (2 * 760, 3 * 500 + 44),
        10_000,
        &[
            "Metrics against the drawn parameters (12 instances; 1 diverged)",
            "inside the envelope",
            "leaves it",
            "not settled (1), drawn at the top",
            "diverged (1), drawn at the top",
        ],
    );
    // No axis reaches the diverged run's values (4000, 2000 s, 9000 N m) nor the unsettled run's
    // 200 s: the largest number drawn is an I_h tick (at most 500 kg m^2 here).
    let top = svg_numbers(&svg)
        .into_iter()
        .fold(0.0, |m: f64, v| m.max(v.abs()));
    assert!(top <= 500.0, "an axis reaches {top}");
    let index = std::fs::read_to_string(plots.join("index.md")).unwrap();
    assert!(index.contains("crosses for runs that leave it"), "{index}");
    assert_svg(
        &plots.join("histograms.svg"),
        (3 * 760, 500 + 44), // the three metrics of this table
        10_000,
        &["(1 not settled, not counted)"],
    );
}

/// Issue 27, items 3 and 4: on the feasible-region map, a diverged cell (4321) no longer
/// stretches the colour scale over the feasible cells (0.84-0.93: one colour before); the best
/// feasible cell and the case's own gains are marked; on a settling-time map an unsettled cell is
/// "–" (no value), not the horizon.
#[test]
fn heat_map_scale_leaves_diverged_cells_out_and_marks_the_best_and_the_case_gains() {
    let tmp = tempfile::tempdir().unwrap();
    let mut csv = String::from(
        "instance,case,law,law.k1,law.k3,max_e_over_rho,first_violation_s,settling_time_s,settled,diverged\n",
    );
    let mut id = 0;
    for k3 in [150.0, 250.0, 400.0] {
        for k1 in [10.0, 20.0, 30.0] {
            let row = match id {
                0 => "4321,1.5,200,0,1".to_string(), // diverged
                1 => "1.2,30.5,200,0,0".to_string(), // leaves, never settles
                8 => "0.84,,41,1,0".to_string(),     // the best, at k1 = 30, k3 = 400
                _ => format!("0.{},,{},1,0", 85 + id, 50 + id),
            };
            csv.push_str(&format!("{id},1,ppc,{k1},{k3},{row}\n"));
            id += 1;
        }
    }
    std::fs::write(tmp.path().join("metrics.csv"), csv).unwrap();
    let out = ok(&["plot", s(tmp.path())]);
    assert!(
        out.contains("grid: law.k1 x law.k3 (3 x 3 values)"),
        "{out}"
    );
    let svg = assert_svg(
        &tmp.path().join("plots").join("heatmap-max_e_over_rho.svg"),
        (980, 640),
        10_000,
        &[
            "1 diverged cells take the top colour",
            "ring: the best feasible cell, k1 = 30 N m/rad, k3 = 400 N m s/rad (max |e|/ρ = 0.84)",
            "cross: the case 1 preset, k1 = 20 N m/rad, k3 = 250 N m s/rad",
            "4321",
        ],
    );
    // Every number drawn but the diverged cell's is an axis tick (at most 400) or on the colour
    // scale (0.84-1.2): with the diverged cell in the scale its ticks would reach 4000.
    let others: Vec<f64> = svg_numbers(&svg)
        .into_iter()
        .filter(|&v| v != 4321.0)
        .collect();
    assert!(others.iter().all(|&v| v <= 400.0), "{others:?}");
    assert!(
        others.iter().any(|&v| v > 0.84 && v < 1.2),
        "colour-scale ticks: {others:?}"
    );
    // Settling time: the unsettled cell (id 1; id 0 diverged) has no value.
    ok(&[
        "plot",
        s(tmp.path()),
        "--metric",
        "settling_time_s",
        "--out",
        s(&tmp.path().join("st")),
    ]);
    let st =
        std::fs::read_to_string(tmp.path().join("st").join("heatmap-settling_time_s.svg")).unwrap();
    assert!(
        st.contains("–: not settled (1 of 9 cells)"),
        "no not-settled note"
    );
}

/// Issue 27, item 5: a sweep of a delay axis x Latin-hypercube plants (the same draws at each
/// delay, so each plant.l value repeats) drew a "heat map over delay x l" as if the draws were a
/// grid, and no histograms. The sweep file says which parameters are axes: no heat map, the
/// histograms over all instances and per delay, the scatter coloured by the delay.
#[test]
fn axes_x_random_sweep_draws_histograms_per_axis_value_and_no_heat_map_over_the_draws() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("ax.toml");
    std::fs::write(
        &file,
        "[sweep]\nname = \"ax\"\n[base]\ncase = 1\n[numerics]\nhorizon_s = 5.0\n[axes]\n\"und.torque_delay_s\" = [0.0, 0.15]\n\
         [random]\nsamples = 6\nmethod = \"latin_hypercube\"\n\"plant.l\" = { rel_uniform = 0.2 }\n\"plant.ih\" = { rel_uniform = 0.2 }\n",
    )
    .unwrap();
    let dir = tmp.path().join("ax");
    ok(&[
        "run",
        s(&file),
        "--out",
        s(&dir),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    // The premise: each drawn l appears once per delay value.
    let (h, rows) = read_csv(&dir.join("metrics.csv"));
    let cl = h.iter().position(|x| x == "plant.l").unwrap();
    let mut ls: Vec<&str> = rows.iter().map(|r| r[cl].as_str()).collect();
    ls.sort();
    ls.dedup();
    assert_eq!((rows.len(), ls.len()), (12, 6));
    let out = ok(&["plot", s(&dir)]);
    assert!(out.contains("no heat map"), "{out}");
    assert!(out.contains("random draws in plant.l, plant.ih"), "{out}");
    let plots = dir.join("plots");
    assert!(!plots.join("heatmap-max_e_over_rho.png").exists());
    assert_png(&plots.join("histograms.png"), (3 * 760, 2 * 500 + 44));
    for (v, shown) in [("0", "delay = 0 s"), ("0.15", "delay = 0.15 s")] {
        assert_svg(
            &plots.join(format!("histograms-und.torque_delay_s-{v}.svg")),
            (3 * 760, 2 * 500 + 44),
            10_000,
            &["Metrics over 6 instances", shown],
        );
    }
    assert_svg(
        &plots.join("scatter.svg"),
        (2 * 760, 3 * 500 + 44),
        10_000,
        &["colour: delay", "delay = 0 s", "delay = 0.15 s"],
    );
}

//! Inputs found by a hostile user (issue 12): each gives a clear error naming the field (exit
//! status 1), never a panic (101), an abort (134) or a run that does not end.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::process::Command;

/// The system allocator, counting the bytes each thread asks for, so a test can say that a
/// refusal came before any large allocation (where a wall-clock bound would flake on a loaded
/// machine).
struct Counting;

thread_local! {
    static ALLOCATED: Cell<u64> = const { Cell::new(0) };
}

fn count(bytes: usize) {
    // `try_with`: nothing is counted while the thread's locals are torn down.
    let _ = ALLOCATED.try_with(|a| a.set(a.get().saturating_add(bytes as u64)));
}

/// Bytes this thread has allocated so far (frees not subtracted).
fn allocated() -> u64 {
    ALLOCATED.with(Cell::get)
}

// SAFETY: every call is passed on to `System` unchanged; the counting touches only a
// const-initialised thread-local `Cell`, which neither allocates nor re-enters the allocator.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count(layout.size());
        // SAFETY: the caller's contract for `alloc` is `System.alloc`'s.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count(layout.size());
        // SAFETY: the caller's contract for `alloc_zeroed` is `System.alloc_zeroed`'s.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count(new_size.saturating_sub(layout.size()));
        // SAFETY: the caller's contract for `realloc` is `System.realloc`'s.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract for `dealloc` is `System.dealloc`'s.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn flexsweep(args: &[&str]) -> (Option<i32>, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_flexsweep"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).to_string(),
    )
}

#[test]
fn out_of_range_plants_and_budgets_are_refused_by_name() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let o = out.to_str().unwrap();
    for (args, names) in [
        (vec!["modes", "--elements", "0"], "--elements 0"),
        (vec!["modes", "--elements", "100000"], "--elements 100000"),
        (vec!["modes", "--l", "1e300"], "`plant.l` = 1e300"),
        (
            vec!["simulate", "--horizon", "1", "--l", "1e300", "--out", o],
            "`plant.l` = 1e300",
        ),
        (
            vec!["simulate", "--horizon", "1", "--l", "1e-300", "--out", o],
            "`plant.l` = 1e-300",
        ),
        (
            vec!["simulate", "--horizon", "1", "--r", "1e300", "--out", o],
            "`plant.r`",
        ),
        (
            vec!["simulate", "--horizon", "1", "--rho-m", "1e300", "--out", o],
            "`plant.rho_m`",
        ),
        (
            vec![
                "simulate",
                "--horizon",
                "1",
                "--rho-m",
                "1e-300",
                "--tier",
                "kernel",
                "--out",
                o,
            ],
            "`plant.rho_m`",
        ),
        (
            vec!["simulate", "--horizon", "1", "--ei", "1e300", "--out", o],
            "`plant.ei`",
        ),
        (
            vec!["simulate", "--horizon", "1e9", "--out", o],
            "`numerics.horizon_s`",
        ),
        (
            vec!["simulate", "--horizon", "1", "--dt", "10", "--out", o],
            "`numerics.dt` = 10: must not exceed numerics.horizon_s",
        ),
        (
            vec!["simulate", "--horizon", "5", "--k2", "1e300", "--out", o],
            "`law.k2`",
        ),
        (
            vec![
                "simulate",
                "--horizon",
                "5",
                "--noise-sine-amp",
                "1e300",
                "--out",
                o,
            ],
            "`und.noise_sine_amp`",
        ),
    ] {
        let (code, err) = flexsweep(&args);
        assert_eq!(code, Some(1), "{args:?}: {err}");
        assert!(
            err.starts_with("error: ") && err.contains(names),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn sweep_file_messages_say_what_is_wrong() {
    let d = tempfile::tempdir().unwrap();
    for (text, want) in [
        (
            "[sweep]\nseed = 4294967297\n",
            ":2: key `sweep.seed`: expected an integer in 0..=4294967295",
        ),
        (
            "[base]\ncase = 1.0\n",
            "expected 1 or 2 (the paper's gain cases), found 1.0",
        ),
        (
            "[base]\n\"law.kp\" = 5.0\n",
            "`law.kp` is a gain of the PID law, but this instance uses `ppc`",
        ),
        (
            "[axes]\n\"law.k1\" = { linspace = [5.0, 40.0, 1] }\n",
            "would drop the stop",
        ),
        (
            "[numerics]\nhorizon_s = 1e9\n",
            ":2: key `numerics.horizon_s`",
        ),
        // Out-of-range values are shown as written, not as 300 digits.
        (
            "[base]\n\"law.k2\" = 1e300\n",
            "instance 0: law.k2 = 1e300 must be in",
        ),
    ] {
        let f = d.path().join("s.toml");
        std::fs::write(&f, text).unwrap();
        let err = flexsweep::sweep::load(&f).unwrap_err().to_string();
        assert!(err.contains(want), "{text:?}: {err}");
    }
}

/// An `[instances]` CSV: a column given twice is refused (it used to be accepted, the last value
/// winning), and errors name the file's own line, blank lines counted (the reader skips them).
#[test]
fn instance_csv_errors_name_the_line_and_refuse_repeated_columns() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("s.toml"), "[instances]\ncsv = \"i.csv\"\n").unwrap();
    for (csv, want) in [
        (
            "plant.l,plant.l\n5.0,5.1\n",
            "i.csv:1: key `plant.l`: column `plant.l` appears twice",
        ),
        (
            "plant.l\n5.0\n\n5.5\nx\n",
            "i.csv:5: key `plant.l`: expected a number, found `x`",
        ),
        (
            "plant.l\r\n5.0\r\n\r\n\r\nx\r\n",
            "i.csv:5: key `plant.l`: expected a number",
        ),
        (
            "plant.l\n5.0\n\n\n5.5,3\n",
            "i.csv:5: 2 fields, but the header has 1",
        ),
    ] {
        std::fs::write(d.path().join("i.csv"), csv).unwrap();
        let err = flexsweep::sweep::load(&d.path().join("s.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains(want), "{csv:?}: {err}");
    }
}

/// A diverged run's trajectory file ends at its last sample, not in rows of zeros.
#[test]
fn a_diverged_trajectory_ends_at_its_last_sample() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("div");
    // A stiff PID loop behind a long delay grows without bound (the conformance set's diverging kind).
    let st = Command::new(env!("CARGO_BIN_EXE_flexsweep"))
        .args([
            "simulate",
            "--tier",
            "kernel",
            "--backend",
            "cpu",
            "--law",
            "pid",
            "--kp",
            "100000",
            "--kd",
            "0",
            "--ki",
            "0",
            "--torque-delay-s",
            "0.3",
            "--horizon",
            "20",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let m = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let (h, r) = {
        let mut l = m.lines();
        (
            l.next().unwrap().split(',').collect::<Vec<_>>(),
            l.next().unwrap().split(',').collect::<Vec<_>>(),
        )
    };
    assert_eq!(
        r[h.iter().position(|x| *x == "diverged").unwrap()],
        "1",
        "{m}"
    );
    let at: f64 = r[h.iter().position(|x| *x == "diverged_at_s").unwrap()]
        .parse()
        .unwrap();
    let t = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let times: Vec<f64> = t
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert!(
        times.len() > 1 && times.windows(2).all(|w| w[1] > w[0]),
        "times increase to the end"
    );
    assert!(
        *times.last().unwrap() <= at + 1e-9 && *times.last().unwrap() < 20.0,
        "ends by the divergence at {at} s: {:?}",
        times.last()
    );
}

/// Gains at the accepted maximum in f32: every metric cell is a finite number or empty (an
/// input beyond 2^50 N m would be flagged diverged, never written as inf).
#[test]
fn extreme_gains_in_f32_give_finite_metrics() {
    let d = tempfile::tempdir().unwrap();
    for (k1, k2) in [("1e12", "1e12"), ("1e12", "0.1")] {
        let out = d.path().join(format!("g{k1}-{k2}"));
        let st = Command::new(env!("CARGO_BIN_EXE_flexsweep"))
            .args([
                "simulate",
                "--tier",
                "kernel",
                "--backend",
                "cpu",
                "--precision",
                "f32",
                "--k1",
                k1,
                "--k2",
                k2,
                "--horizon",
                "10",
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
        let m = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
        let row = m.lines().nth(1).unwrap();
        for cell in row.split(',').take(17) {
            assert!(
                cell.is_empty() || cell.parse::<f64>().is_ok_and(f64::is_finite),
                "k1 {k1}, k2 {k2}: cell `{cell}` in {row}"
            );
        }
    }
}

/// Sizes are counted before anything is allocated and refused with the number, the limit and
/// the key, at once (each of these used to abort on a failed allocation).
#[test]
fn huge_expansions_are_refused_before_allocation() {
    let d = tempfile::tempdir().unwrap();
    for (text, want) in [
        ("[axes]\n\"plant.l\" = { linspace = [4.0, 6.0, 1000000] }\n\"plant.ei\" = { linspace = [100.0, 140.0, 1000000] }\n", "make 1000000000000 instances; at most 100000000"),
        ("[axes]\n\"plant.l\" = { linspace = [4.0, 6.0, 1000] }\n\"plant.ei\" = { linspace = [100.0, 140.0, 1000] }\n\"plant.ih\" = { linspace = [300.0, 500.0, 1000] }\n", "make 1000000000 instances"),
        ("[random]\nsamples = 100000001\n\"plant.l\" = { uniform = [4.0, 6.0] }\n", ":2: key `random.samples`: expected an integer in 1..=100000000"),
        ("[axes]\n\"plant.l\" = { linspace = [4.0, 6.0, 100] }\n[random]\nsamples = 1000001\n\"plant.ei\" = { uniform = [100.0, 140.0] }\n", "the axes x samples make 100000100 instances"),
    ] {
        let f = d.path().join("big.toml");
        std::fs::write(&f, text).unwrap();
        let before = allocated();
        let err = flexsweep::sweep::load(&f).unwrap_err().to_string();
        let bytes = allocated() - before;
        assert!(err.contains(want), "{text:?}: {err}");
        // The axes' own values take up to ~64 MB (two axes of 10^6); the smallest of the refused
        // tables would take 8 GB (10^9 instances of one number each).
        assert!(bytes < 1 << 30, "{text:?}: refused only after allocating {bytes} bytes");
    }
    let f = d.path().join("s.toml");
    std::fs::write(&f, "[search]\npopulation = 100000\n[gains]\n\"law.k1\" = [5.0, 60.0]\n[uncertainty]\nsamples = 1000000\n\"plant.l\" = { uniform = [4.0, 6.0] }\n").unwrap();
    let err = flexsweep::search::load_search(&f).unwrap_err().to_string();
    assert!(
        err.contains("key `search.population`") && err.contains("at most 10000000"),
        "{err}"
    );
}

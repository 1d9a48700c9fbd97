//! The progress of a run on stderr: an indicatif bar on a terminal, else
//! one plain line every few seconds (a batch job's log).

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Progress: an indicatif bar on a terminal, else one plain line every few seconds.
pub(crate) struct Progress {
    /// Scenarios solved so far, counted by the workers.
    pub(crate) done: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
    handle: Option<std::thread::JoinHandle<()>>,
}

impl Progress {
    /// Starts showing the progress towards `total` scenarios (nothing when `quiet`).
    pub(crate) fn start(total: u64, quiet: bool) -> Self {
        let done = Arc::new(AtomicU64::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let handle = (!quiet).then(|| {
            let (done, stop) = (done.clone(), stop.clone());
            std::thread::spawn(move || {
                if std::io::stderr().is_terminal() && std::env::var("TERM").map_or(true, |t| t != "dumb") {
                    bar(total, &done, &stop);
                } else {
                    lines(total, &done, &stop);
                }
            })
        });
        Progress { done, stop, handle }
    }

    /// Stops showing the progress (the bar is cleared).
    pub(crate) fn finish(mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// An indicatif bar of `done` out of `total` scenarios, until `stop`.
fn bar(total: u64, done: &AtomicU64, stop: &AtomicBool) {
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {human_pos}/{human_len} scenarios  {rate}  ETA {eta}")
            .expect("valid template")
            .with_key("rate", |st: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = write!(w, "{:.0}/s", st.per_sec());
            }),
    );
    while !stop.load(Ordering::Relaxed) {
        bar.set_position(done.load(Ordering::Relaxed));
        std::thread::sleep(Duration::from_millis(200));
    }
    bar.set_position(done.load(Ordering::Relaxed));
    bar.finish_and_clear();
}

/// One plain line every 5 s of `done` out of `total` scenarios, the rate and the ETA, until `stop`.
fn lines(total: u64, done: &AtomicU64, stop: &AtomicBool) {
    let t0 = Instant::now();
    let mut last = Instant::now();
    while !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(100));
        if last.elapsed() >= Duration::from_secs(5) {
            last = Instant::now();
            let d = done.load(Ordering::Relaxed);
            let rate = d as f64 / t0.elapsed().as_secs_f64();
            let eta = if rate > 0.0 { (total - d) as f64 / rate } else { f64::INFINITY };
            eprintln!(
                "progress: {d}/{total} scenarios ({:.1} %), {rate:.0}/s, ETA {}",
                100.0 * d as f64 / total.max(1) as f64,
                hms(eta)
            );
        }
    }
}

/// Seconds as h:mm:ss.
pub fn hms(s: f64) -> String {
    if !s.is_finite() {
        return "?".into();
    }
    let s = s.round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s % 3600 / 60, s % 60)
}

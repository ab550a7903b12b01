//! `--backend auto` (issue 26): it spends about a tenth of the job at most on choosing, so a job of a
//! few CPU seconds looks for no adapter, a real GPU is taken untimed and a software one is opened
//! and timed only for a long job; `cpu` and `gpu` time nothing. And the pool a sweep runs on has
//! no worker left running when it returns (issue 25 item 8).

use freepitch::batch::backend::{
    choose_backend, on_joined_pool, Backend, BackendChoice, BackendError, Calibration, CpuBackend,
    GpuAdapter, Job, WORKER_NAME,
};
use freepitch::batch::PointResult;

use std::sync::atomic::{AtomicUsize, Ordering};

/// A stand-in GPU: the CPU path under another name.
struct FakeGpu;
impl Backend for FakeGpu {
    fn describe(&self) -> String {
        "fake gpu".into()
    }
    fn solve(&self, jobs: &[Job]) -> Result<Vec<Vec<PointResult>>, BackendError> {
        Ok(CpuBackend::default().solve_all(jobs))
    }
}

/// An adapter that counts how often it is found and opened.
struct FakeAdapter {
    software: bool,
    opened: &'static AtomicUsize,
}
impl GpuAdapter for FakeAdapter {
    fn name(&self) -> String {
        "fake adapter".into()
    }
    fn software(&self) -> bool {
        self.software
    }
    fn open(self: Box<Self>) -> Result<Box<dyn Backend>, BackendError> {
        self.opened.fetch_add(1, Ordering::SeqCst);
        Ok(Box::new(FakeGpu))
    }
}

/// Two designs of the shipped main space, and the points of a run `times` as long.
fn calibration(times: f64) -> Calibration {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("designs/heinzen-graupner-10x8.space.toml");
    let space = freepitch::sweep::space::load_space(&path).unwrap();
    let sample = freepitch::sweep::bench::jobs_sample(&space, 2);
    let points: usize = sample.iter().map(|j| j.points.len()).sum();
    Calibration {
        sample,
        job_points: (points as f64 * times) as u64,
    }
}

/// Chooses with `choice` on a run `times` the sample; (note, adapters found, adapters opened).
fn choose(choice: BackendChoice, times: f64, software: bool) -> (String, usize, usize) {
    static FOUND: AtomicUsize = AtomicUsize::new(0);
    static OPENED: AtomicUsize = AtomicUsize::new(0);
    let _one_at_a_time = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    FOUND.store(0, Ordering::SeqCst);
    OPENED.store(0, Ordering::SeqCst);
    let find = move || -> Result<Box<dyn GpuAdapter>, BackendError> {
        FOUND.fetch_add(1, Ordering::SeqCst);
        Ok(Box::new(FakeAdapter {
            software,
            opened: &OPENED,
        }))
    };
    let c = choose_backend(choice, CpuBackend::default(), &calibration(times), &find).unwrap();
    let note = format!("{} | {}", c.backend.describe(), c.note);
    (
        note,
        FOUND.load(Ordering::SeqCst),
        OPENED.load(Ordering::SeqCst),
    )
}
static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn auto_looks_for_no_adapter_for_a_job_of_a_few_cpu_seconds() {
    // The main job's size (288 times two designs); the CPU path solves it in well under 5 s.
    let (note, found, opened) = choose(BackendChoice::Auto, 288.0, false);
    assert_eq!((found, opened), (0, 0), "{note}");
    assert!(note.starts_with("cpu (rayon"), "{note}");
    assert!(note.contains("no adapter looked for"), "{note}");
    assert!(note.contains("choosing took"), "{note}");
}

#[test]
fn auto_takes_a_real_gpu_untimed_for_a_long_job() {
    let (note, found, opened) = choose(BackendChoice::Auto, 1e9, false);
    assert_eq!((found, opened), (1, 1), "{note}");
    assert!(
        note.starts_with("fake gpu | backend auto: fake gpu"),
        "{note}"
    );
}

#[test]
fn auto_times_a_software_adapter_only_for_a_long_job() {
    let (note, found, opened) = choose(BackendChoice::Auto, 1e9, true);
    assert_eq!((found, opened), (1, 1), "{note}");
    assert!(note.contains("calibration sample"), "{note}");
}

#[test]
fn cpu_and_gpu_choices_time_nothing() {
    let (note, found, opened) = choose(BackendChoice::Cpu, 1e9, false);
    assert_eq!((found, opened), (0, 0), "{note}");
    assert!(note.ends_with(" | backend cpu"), "{note}");
    let (note, found, opened) = choose(BackendChoice::Gpu, 1.0, true);
    assert_eq!((found, opened), (1, 1), "{note}");
    assert_eq!(note, "fake gpu | backend fake gpu");
}

#[test]
fn the_workers_of_a_joined_pool_have_exited_when_it_returns() {
    let workers = || {
        (std::fs::read_dir("/proc/self/task").unwrap().flatten())
            .filter_map(|t| std::fs::read_to_string(t.path().join("comm")).ok())
            .filter(|name| name.starts_with(WORKER_NAME))
            .count()
    };
    // Work on every worker, so each has started (and named itself) before the pool ends.
    let per_worker: usize = on_joined_pool(4, || {
        rayon::broadcast(|_| std::thread::sleep(std::time::Duration::from_millis(20)));
        workers()
    })
    .unwrap();
    assert_eq!(per_worker, 4);
    // Exited, not merely told to: they run no thread-exit code while the process exits.
    assert_eq!(workers(), 0);
}

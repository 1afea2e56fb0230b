//! Running a plan: one task per surface (its load-area curve, loads in
//! increasing order, each warm-started from the previous), tasks in parallel
//! on a rayon pool, as many at once as the memory budget allows.

use std::sync::{Condvar, Mutex};

use rayon::prelude::*;

use super::manifest::{Plan, PlannedSurface};
use super::sink::{ResultRow, ResultsDir, SinkError};
use crate::contact::{Contact, ContactError};
use crate::export::{
    CaseLabel, MapsAsked, StressMaps, StressMapsError, case_folders, case_maps_done, imposed_text, stresses_below,
    write_case_maps, write_case_record,
};
use crate::memory::{TooLarge, available_bytes, contact_bytes};
use crate::prepare::prepare;
use crate::solver::Control;
use crate::stress::check_request;
use crate::surface::SurfaceError;

/// A share of the cases for one process of a cluster job: the tasks whose
/// index (in manifest order) is `index` modulo `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard, from 0.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// Every task.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `I/N` (`0 <= I < N`), or `auto`: `SLURM_ARRAY_TASK_ID` minus
    /// `SLURM_ARRAY_TASK_MIN` of `SLURM_ARRAY_TASK_COUNT` (a Slurm job array),
    /// else `JOB_COMPLETION_INDEX` (a Kubernetes indexed job) of
    /// `ASPERITY_SHARD_COUNT`.
    pub fn parse(text: &str, env: impl Fn(&str) -> Option<String>) -> Result<Shard, String> {
        let number =
            |name: &str, v: &str| v.trim().parse::<usize>().map_err(|_| format!("{name} = '{v}' is not a number"));
        let (index, count) = if text == "auto" {
            if let (Some(id), Some(n)) = (env("SLURM_ARRAY_TASK_ID"), env("SLURM_ARRAY_TASK_COUNT")) {
                let id = number("SLURM_ARRAY_TASK_ID", &id)?;
                let min =
                    env("SLURM_ARRAY_TASK_MIN").map(|m| number("SLURM_ARRAY_TASK_MIN", &m)).transpose()?.unwrap_or(0);
                (
                    id.checked_sub(min).ok_or("SLURM_ARRAY_TASK_ID is below SLURM_ARRAY_TASK_MIN")?,
                    number("SLURM_ARRAY_TASK_COUNT", &n)?,
                )
            } else if let Some(id) = env("JOB_COMPLETION_INDEX") {
                let n =
                    env("ASPERITY_SHARD_COUNT").ok_or("JOB_COMPLETION_INDEX is set but ASPERITY_SHARD_COUNT is not")?;
                (number("JOB_COMPLETION_INDEX", &id)?, number("ASPERITY_SHARD_COUNT", &n)?)
            } else {
                return Err("--shard auto needs SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT (a Slurm job array), \
                            or JOB_COMPLETION_INDEX and ASPERITY_SHARD_COUNT"
                    .into());
            }
        } else {
            let (i, n) = text.split_once('/').ok_or_else(|| format!("'{text}' is not I/N or auto"))?;
            (number("shard index", i)?, number("shard count", n)?)
        };
        if count == 0 || index >= count {
            return Err(format!("shard {index}/{count}: need 0 <= I < N"));
        }
        Ok(Shard { index, count })
    }

    /// True when task `task` belongs to this shard.
    pub fn owns(&self, task: usize) -> bool {
        task % self.count == self.index
    }
}

/// What a run reports as it goes (the library prints nothing itself).
pub trait Observer: Sync {
    /// A solve of `surface` at `case` (the load or the approach as words:
    /// `100.000 MPa`, `approach 50.000 nm`) reached iteration `iteration`.
    fn iteration(&self, _surface: &str, _case: &str, _iteration: usize) {}
    /// A case finished (or was found done).
    fn case_done(&self, _row: &ResultRow, _skipped: bool) {}
    /// A surface could not be read or solved; its remaining cases are lost.
    fn task_failed(&self, _surface: &str, _error: &str) {}
    /// Something the user should know (overrides, assumptions).
    fn warning(&self, _message: &str) {}
}

/// An observer that ignores everything.
pub struct Silent;
impl Observer for Silent {}

/// How to run a plan.
#[derive(Clone, Copy, Debug)]
pub struct RunOptions {
    /// Threads of the pool (0: all cores).
    pub jobs: usize,
    /// The share of the tasks to run.
    pub shard: Shard,
    /// Bytes the solves may hold at once (`None`: 3/4 of the available memory).
    pub memory_budget: Option<u64>,
    /// Solve surfaces larger than the budget anyway (one at a time).
    pub force: bool,
}

/// Counts of a run.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RunSummary {
    /// Cases in this shard.
    pub cases: usize,
    /// Solved now.
    pub solved: usize,
    /// Found done in the results folder.
    pub skipped: usize,
    /// Solved but not converged.
    pub not_converged: usize,
    /// Cases lost because their surface failed.
    pub failed: usize,
    /// Surfaces that failed.
    pub failed_surfaces: usize,
    /// Cases whose maps could not be written (their rows are kept; the maps
    /// are drawn on the next run).
    pub maps_failed: usize,
    /// The surfaces that failed, with why, in manifest order.
    pub failures: Vec<(String, String)>,
}

/// Errors that stop a run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The results folder failed.
    #[error(transparent)]
    Sink(#[from] SinkError),
    /// The thread pool could not be built.
    #[error("thread pool: {0}")]
    Pool(String),
}

/// A counting semaphore over bytes.
struct Budget {
    free: Mutex<u64>,
    released: Condvar,
    total: u64,
}

impl Budget {
    /// Waits until `want` bytes (at most the whole budget) are free.
    fn acquire(&self, want: u64) -> u64 {
        let want = want.min(self.total);
        let mut free = self.free.lock().expect("budget lock");
        while *free < want {
            free = self.released.wait(free).expect("budget lock");
        }
        *free -= want;
        want
    }

    fn release(&self, got: u64) {
        *self.free.lock().expect("budget lock") += got;
        self.released.notify_all();
    }
}

/// Runs the cases of `plan` in this shard that `sink` does not hold yet.
pub fn run(
    plan: &Plan,
    sink: &Mutex<ResultsDir>,
    options: &RunOptions,
    observer: &dyn Observer,
) -> Result<RunSummary, RunError> {
    let threads =
        if options.jobs == 0 { std::thread::available_parallelism().map_or(1, |n| n.get()) } else { options.jobs };
    let pool =
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| RunError::Pool(e.to_string()))?;
    let total = options.memory_budget.or_else(|| available_bytes().map(|m| m / 4 * 3)).unwrap_or(4 << 30);
    let budget = Budget { free: Mutex::new(total), released: Condvar::new(), total };
    let tasks: Vec<(usize, &PlannedSurface)> =
        plan.surfaces.iter().enumerate().filter(|(i, _)| options.shard.owns(*i)).collect();
    let summary = Mutex::new(RunSummary { cases: tasks.len() * plan.setup.values.len(), ..Default::default() });
    let first_error: Mutex<Option<SinkError>> = Mutex::new(None);
    pool.install(|| {
        tasks.par_iter().with_max_len(1).for_each(|&(_, surface)| {
            let outcome = run_task(plan, surface, sink, &budget, observer, &summary, options.force);
            match outcome {
                Ok(()) => {}
                Err(TaskError::Sink(e)) => {
                    // The write that failed, rather than the refusals of
                    // the workers that stopped after it.
                    let mut first = first_error.lock().expect("lock");
                    if first.as_ref().is_none_or(|f| matches!(f, SinkError::Stopped { .. })) {
                        *first = Some(e);
                    }
                }
                Err(TaskError::Case(message, lost)) => {
                    observer.task_failed(&surface.name, &message);
                    let mut s = summary.lock().expect("lock");
                    s.failed += lost;
                    s.failed_surfaces += 1;
                    s.failures.push((surface.name.clone(), message));
                }
            }
        });
    });
    if let Some(e) = first_error.into_inner().expect("lock") {
        return Err(e.into());
    }
    let mut summary = summary.into_inner().expect("lock");
    let order = |name: &str| plan.surfaces.iter().position(|s| s.name == name);
    summary.failures.sort_by_key(|(name, _)| order(name));
    Ok(summary)
}

/// The manifest keys that give what a preparation error asks for.
fn manifest_hint(e: &crate::prepare::PrepareError) -> Option<&'static str> {
    use crate::io::ScaleError;
    use crate::prepare::PrepareError;
    match e {
        PrepareError::Scale { problem: ScaleError::NoPixelSize(_), .. } => {
            Some("pixel_size or size in its [[surface]]")
        }
        PrepareError::Scale { problem: ScaleError::NoHeightUnit, .. } => {
            Some("height_unit or height_scale in its [[surface]]")
        }
        PrepareError::Scale { problem: ScaleError::IntegerNeedsScale, .. } => {
            Some("height_scale or height_unit in its [[surface]]")
        }
        PrepareError::NotHeights { hint, .. } if hint.starts_with("choose a channel") => {
            Some("channel = ... in its [[surface]]")
        }
        _ => None,
    }
}

enum TaskError {
    Sink(SinkError),
    /// The message and the number of cases lost.
    Case(String, usize),
}

/// After a failed write to the results folder no task solves or writes
/// anything more: the run stops, and the next one resumes.
fn stop_if_a_write_failed(sink: &Mutex<ResultsDir>) -> Result<(), TaskError> {
    let s = sink.lock().expect("sink lock");
    if s.is_stopped() { Err(TaskError::Sink(SinkError::Stopped { path: s.dir().to_path_buf() })) } else { Ok(()) }
}

fn run_task(
    plan: &Plan,
    surface: &PlannedSurface,
    sink: &Mutex<ResultsDir>,
    budget: &Budget,
    observer: &dyn Observer,
    summary: &Mutex<RunSummary>,
    force: bool,
) -> Result<(), TaskError> {
    let keys: Vec<String> = plan.setup.values.iter().map(|&p| plan.case_key(surface, p)).collect();
    let load_names = case_folders(plan.setup.control, &plan.setup.values);
    let describe = |value: f64| imposed_text(plan.setup.control, value);
    let results = sink.lock().expect("sink lock").dir().to_path_buf();
    let maps_of =
        |k: usize| std::path::Path::new("maps").join(super::sink::surface_folder(&surface.name)).join(&load_names[k]);
    // A case is done when its row is in the folder and, with maps asked
    // for, its maps (and stress maps) are too, each recording the case's
    // key (else it is solved again to draw them).
    let asked = MapsAsked { stresses: plan.setup.stress.is_some() };
    let drawn = |k: usize| case_maps_done(&results.join(maps_of(k)), &keys[k], asked);
    let todo: Vec<bool> = {
        let s = sink.lock().expect("sink lock");
        keys.iter().enumerate().map(|(k, key)| !s.contains(key) || (plan.maps && !drawn(k))).collect()
    };
    let skipped = todo.iter().filter(|t| !**t).count();
    if skipped > 0 {
        summary.lock().expect("lock").skipped += skipped;
        let s = sink.lock().expect("sink lock");
        for row in s.rows().iter().filter(|r| keys.contains(&r.key)) {
            observer.case_done(row, true);
        }
    }
    if skipped == keys.len() {
        return Ok(());
    }
    stop_if_a_write_failed(sink)?;
    let lost = |done_before: usize| keys.len() - skipped - done_before;
    if let Some(problem) = &surface.problem {
        return Err(TaskError::Case(problem.clone(), lost(0)));
    }
    let spec = crate::prepare::SurfaceSpec { force, ..surface.spec.clone() };
    let prepared = prepare(&spec).map_err(|e| {
        let hint = manifest_hint(&e).map(|h| format!(" ({h})")).unwrap_or_default();
        TaskError::Case(format!("{e}{hint}"), lost(0))
    })?;
    for w in &prepared.warnings {
        observer.warning(w);
    }
    let grid = prepared.grid;
    if let Some(request) = &plan.setup.stress {
        check_request(&request.depths, grid)
            .map_err(|e| TaskError::Case(format!("{}: stress: {e}", surface.spec.path.display()), lost(0)))?;
    }
    let boundary = plan.setup.boundary;
    let needed = contact_bytes(grid, boundary, plan.setup.extras());
    // More than the machine has: refused unless forced. More than the budget
    // (but not the machine): runs alone.
    if let Some(available) = available_bytes().filter(|&a| !force && needed > a) {
        let e = TooLarge { what: format!("a solve of {} x {} nodes", grid.nx, grid.ny), needed, available };
        return Err(TaskError::Case(format!("{}: {e}", surface.spec.path.display()), lost(0)));
    }
    let got = budget.acquire(needed);
    let result = (|| {
        let heights = prepared.surface;
        let mut contact = Contact::new(&heights).setup(&plan.setup).holes(prepared.holes).build().map_err(|e| {
            let hint = match &e {
                ContactError::Surface(SurfaceError::Holes { .. }) => {
                    " (holes = \"fill\" or \"low\" in its [[surface]])"
                }
                _ => "",
            };
            TaskError::Case(format!("{}: {e}{hint}", surface.spec.path.display()), lost(0))
        })?;
        // The contact keeps what it needs of the surface: the heights go.
        drop(heights);
        for w in contact.warnings() {
            observer.warning(&format!("{}: {w}", surface.name));
        }
        for (k, (&value, key)) in plan.setup.values.iter().zip(&keys).enumerate() {
            stop_if_a_write_failed(sink)?;
            if !todo[k] {
                // A load done before: the next starts afresh, as it did then.
                contact.forget();
                continue;
            }
            let at = describe(value);
            let mut observe = |it: usize, _: f64| {
                observer.iteration(&surface.name, &at, it);
                std::ops::ControlFlow::Continue(())
            };
            let solved = match plan.setup.control {
                Control::Load => contact.solve_observed(value, &mut observe),
                Control::Approach => contact.solve_approach_observed(value, &mut observe),
            };
            let solution = solved.map_err(|e| {
                let done = todo[..k].iter().filter(|t| **t).count();
                TaskError::Case(format!("{} at {at}: {e}", surface.name), lost(done))
            })?;
            let pressure = solution.mean_pressure;
            let mut case = contact.summary(&solution);
            let label = CaseLabel {
                surface: surface.name.clone(),
                mean_pressure: pressure,
                load: case.load_n,
                pmax: plan.setup.material.pmax,
                key: plan.maps.then(|| key.clone()),
            };
            // Every map of the case written: then its record says so.
            let mut maps_drawn = plan.maps;
            if let Some(request) = &plan.setup.stress {
                let below = |maps: Option<&StressMaps>| stresses_below(request, &solution, grid, boundary, maps);
                let folder =
                    if plan.maps { crate::files::create_folder_within(&results, &maps_of(k)).ok() } else { None };
                let maps = folder.as_deref().map(|dir| StressMaps { dir, label: &label, map_size: plan.map_size });
                let fail = |e: StressMapsError| {
                    let done = todo[..k].iter().filter(|t| **t).count();
                    TaskError::Case(format!("{} at {at}: stresses below the surface: {e}", surface.name), lost(done))
                };
                let stresses = match below(maps.as_ref()) {
                    Ok((stresses, _)) => stresses,
                    Err(StressMapsError::Export(e)) => {
                        // The numbers do not need the pictures: the row is
                        // written, the maps come on the next run.
                        observer.warning(&format!(
                            "stress maps of {} at {} not written: {e}; they are drawn on the next run",
                            surface.name,
                            describe(value)
                        ));
                        summary.lock().expect("lock").maps_failed += 1;
                        maps_drawn = false;
                        below(None).map_err(fail)?.0
                    }
                    Err(e) => return Err(fail(e)),
                };
                case = case.with_stress(&stresses);
            }
            let row = ResultRow {
                surface: surface.name.clone(),
                second: surface.second_name.clone(),
                nx: grid.nx,
                ny: grid.ny,
                pixel_size_m: [grid.dx, grid.dy],
                modulus_pa: plan.setup.material.modulus,
                pmax_pa: plan.setup.material.pmax,
                periodic: plan.setup.periodic(),
                case,
                levelling: surface.spec.level.name().to_string(),
                holes: surface.spec.holes.name().to_string(),
                undefined_points: prepared.undefined_points,
                key: key.clone(),
                channel: prepared.channel.clone(),
                version: crate::VERSION.to_string(),
                control: solution.control.name().to_string(),
            };
            // Maps first: the row is the record that the case is done.
            if plan.maps {
                let written = crate::files::create_folder_within(&results, &maps_of(k))
                    .map_err(|e| e.to_string())
                    .and_then(|dir| {
                        write_case_maps(&dir, &solution, grid, &label, plan.map_size).map_err(|e| e.to_string())?;
                        if maps_drawn { write_case_record(&dir, key).map_err(|e| e.to_string()) } else { Ok(()) }
                    });
                if let Err(e) = written {
                    observer.warning(&format!(
                        "maps of {} at {} not written: {e}; they are drawn on the next run",
                        surface.name,
                        describe(value)
                    ));
                    summary.lock().expect("lock").maps_failed += 1;
                }
            }
            if let Some(w) = row.case.filled_contact_warning() {
                observer.warning(&format!("{} at {}: {w}", surface.name, describe(value)));
            }
            sink.lock().expect("sink lock").append(row.clone()).map_err(TaskError::Sink)?;
            {
                let mut s = summary.lock().expect("lock");
                s.solved += 1;
                if !row.case.converged {
                    s.not_converged += 1;
                }
            }
            observer.case_done(&row, false);
        }
        Ok(())
    })();
    budget.release(got);
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| vars.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
    }

    #[test]
    fn shards_parse_from_text_and_from_cluster_variables() {
        assert_eq!(Shard::parse("1/3", env(&[])), Ok(Shard { index: 1, count: 3 }));
        assert!(Shard::parse("3/3", env(&[])).is_err());
        assert!(Shard::parse("x", env(&[])).is_err());
        let slurm = [("SLURM_ARRAY_TASK_ID", "5"), ("SLURM_ARRAY_TASK_COUNT", "4"), ("SLURM_ARRAY_TASK_MIN", "3")];
        assert_eq!(Shard::parse("auto", env(&slurm)), Ok(Shard { index: 2, count: 4 }));
        let k8s = [("JOB_COMPLETION_INDEX", "1"), ("ASPERITY_SHARD_COUNT", "2")];
        assert_eq!(Shard::parse("auto", env(&k8s)), Ok(Shard { index: 1, count: 2 }));
        let e = Shard::parse("auto", env(&[])).unwrap_err();
        assert!(e.contains("SLURM_ARRAY_TASK_ID"), "{e}");
        assert!(Shard { index: 1, count: 2 }.owns(3) && !Shard { index: 1, count: 2 }.owns(2));
    }

    #[test]
    fn budget_lets_a_task_larger_than_the_total_run_alone() {
        let b = Budget { free: Mutex::new(100), released: Condvar::new(), total: 100 };
        let got = b.acquire(1000);
        assert_eq!(got, 100);
        b.release(got);
        assert_eq!(*b.free.lock().unwrap(), 100);
    }
}

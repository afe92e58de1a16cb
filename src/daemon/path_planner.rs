//! The path planner's own thread: a plan takes tens to hundreds of milliseconds, far more
//! than a cycle, so the cycle hands its [`PathJob`] here and takes the answer on a later
//! cycle ([`super::path_mode`] holds the trolley meanwhile). The cycle never waits: it
//! only sends and polls a channel.

use std::sync::mpsc::{self, Receiver, Sender};
use std::thread::JoinHandle;

use crate::control::path::{PathPlan, PathPlanner, PathRefusal, ProfileSource, Schedule};
use crate::plc::ProfileBlock;
use crate::settings::Settings;

use super::path_mode::PathJob;

/// The path planner of `settings` (its controller as the cycle core builds it) and the
/// PLC's profile block (`None` with a fixed profile); the error says what is wrong.
pub fn for_settings(settings: &Settings) -> Result<(PathPlanner, Option<ProfileBlock>), String> {
    let mut controller = settings.controller.clone();
    controller.operator_ramp = settings.plc.drive;
    let planner = PathPlanner::new(settings.path.clone(), &controller, settings.crane)
        .map_err(|e| e.to_string())?;
    let block = match settings.path.profile_source {
        ProfileSource::Plc => Some(
            ProfileBlock::new(&settings.plc.profile, &settings.plc.map, settings.path.bins)
                .map_err(|e| e.to_string())?,
        ),
        ProfileSource::Fixed => None,
    };
    Ok((planner, block))
}

/// A job's answer.
pub type PathAnswer = (u64, Result<PathPlan, PathRefusal>);

/// The planner thread (stops when dropped: its job channel closes).
pub struct PlannerThread {
    jobs: Option<Sender<PathJob>>,
    answers: Receiver<PathAnswer>,
    handle: Option<JoinHandle<()>>,
}

impl PlannerThread {
    /// Starts the thread with `planner`.
    pub fn spawn(mut planner: PathPlanner) -> std::io::Result<Self> {
        let (jobs, job_rx) = mpsc::channel::<PathJob>();
        let (answer_tx, answers) = mpsc::channel::<PathAnswer>();
        let handle = std::thread::Builder::new()
            .name("antisway-path".into())
            .spawn(move || {
                while let Ok(mut job) = job_rx.recv() {
                    // Only the newest job matters: the cycle has moved on from older ones.
                    while let Ok(newer) = job_rx.try_recv() {
                        job = newer;
                    }
                    let result = planner.plan(&job.request, &job.profile, Schedule::Overlapped);
                    if answer_tx.send((job.id, result)).is_err() {
                        break;
                    }
                }
            })?;
        Ok(Self {
            jobs: Some(jobs),
            answers,
            handle: Some(handle),
        })
    }

    /// Hands a job to the thread (never blocks).
    pub fn send(&self, job: PathJob) {
        if let Some(tx) = &self.jobs {
            if tx.send(job).is_err() {
                tracing::error!("the path planner thread has stopped; path mode cannot plan");
            }
        }
    }

    /// An answer, if one has come.
    pub fn poll(&self) -> Option<PathAnswer> {
        self.answers.try_recv().ok()
    }
}

impl Drop for PlannerThread {
    fn drop(&mut self) {
        self.jobs = None;
        if let Some(h) = self.handle.take() {
            // The thread ends after its current plan (bounded by the planner's search).
            let _ = h.join();
        }
    }
}

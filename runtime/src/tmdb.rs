//! The Task Management Data Base (Sec. II-B, Fig. 3): what the Supervisor knows of every task.

use serde::{Deserialize, Serialize};

/// The life-cycle status of a task.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Status {
    /// Written into the TMDB, not started yet.
    Registered,
    /// Starting: its children and its initial state are being started.
    Starting,
    Running,
    /// Stopped in an orderly way by [`crate::Runtime::shutdown`].
    Terminated,
    /// Stopped by an error (hardware fault, evaluation error, refused action).
    Failed,
    /// Stopped on request by [`crate::Runtime::terminate`] (itself or an ancestor).
    Cancelled,
}

impl Status {
    /// Whether the task takes signals (a Starting task queues them until it runs).
    pub fn is_live(self) -> bool {
        matches!(self, Status::Starting | Status::Running)
    }
}

/// One task's row.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskRecord {
    pub name: String,
    pub level: String,
    pub parent: Option<String>,
    pub children: Vec<String>,
    /// Where the task runs; `"local"` for in-process.
    pub node: String,
    /// The current state (`None` for tasks without states, or before they start).
    pub state: Option<String>,
    pub status: Status,
    /// Simulated time (µs) of the last signal handled, timer fired or status change.
    pub last_activity_us: u64,
    /// How many times the Supervisor restarted it.
    pub restarts: u32,
    /// Why it last failed.
    pub failure: Option<String>,
}

/// The rows, indexed like [`prodc_ir::Program::tasks`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Tmdb {
    pub(crate) records: Vec<TaskRecord>,
}

impl Tmdb {
    pub fn records(&self) -> &[TaskRecord] {
        &self.records
    }
    pub fn query(&self, name: &str) -> Option<&TaskRecord> {
        self.records.iter().find(|r| r.name == name)
    }
    /// The names of the tasks with this status, in task order.
    pub fn with_status(&self, status: Status) -> Vec<&str> {
        self.records.iter().filter(|r| r.status == status).map(|r| r.name.as_str()).collect()
    }
    /// A fixed-width table, one row per task, for `prodc` and tests.
    pub fn render(&self) -> String {
        let mut out = format!(
            "{:<12} {:<11} {:<10} {:<8} {:<10} {:<10} {:>10} {}\n",
            "task", "level", "parent", "node", "state", "status", "last_ms", "restarts"
        );
        for r in &self.records {
            out.push_str(&format!(
                "{:<12} {:<11} {:<10} {:<8} {:<10} {:<10} {:>10} {}\n",
                r.name,
                r.level,
                r.parent.as_deref().unwrap_or("-"),
                r.node,
                r.state.as_deref().unwrap_or("-"),
                format!("{:?}", r.status),
                format!("{}.{:03}", r.last_activity_us / 1000, r.last_activity_us % 1000),
                r.restarts
            ));
        }
        out
    }
}

//! `prodc-runtime`: runs a compiled program's task hierarchy (conscious, unconscious, control),
//! its events, acknowledges and messages through the Post-office, and the Supervisor with its
//! Task Management Data Base, hosting the rule engine inside conscious tasks.
//!
//! Knows nothing of syntax and nothing of any particular robot: control tasks are reached only
//! through the hardware-interface trait.
//!
//! A conscious task's production system is reached through [`ProductionSystem`], which
//! [`EngineProduction`] implements over `prodc-engine`'s Rete engine; and
//! every expression is evaluated by the IR's one interpreter, [`prodc_ir::eval`]. Time is
//! simulated (integer microseconds, no wall clock) and every collection that reaches an output
//! is ordered, so the same program, inputs and hardware script give a byte-identical trace.
//! All traffic crosses the [`Transport`] boundary as serializable [`Envelope`]s, so a networked
//! transport can replace the in-process one without touching task code. The design, the
//! scheduling and the trace format are described in `docs/runtime.md`.

mod engine;
pub mod hardware;
pub mod production;
pub mod routes;
mod runtime;
pub mod tmdb;
pub mod trace;
pub mod transport;

pub use engine::EngineProduction;
pub use hardware::{Hardware, HardwareCtx, HardwareOutput, Request, ScriptedHardware};
pub use prodc_engine::NetworkImage;
pub use production::{EffectSink, Firing, ProductionSystem};
pub use routes::{RouteCount, declared_routes};
pub use runtime::{
    Config, HostFunction, LOCAL_NODE, Runtime, RuntimeError, SupervisorAck, SupervisorTimeout,
};
pub use tmdb::{Status, TaskRecord, Tmdb};
pub use trace::{TraceEntry, TraceKind, concerns, render_entries, render_entry, render_trace, to_jsonl};
pub use transport::{Endpoint, Envelope, InProcess, Transport, TransportError};

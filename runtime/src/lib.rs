//! `prodc-runtime`: runs a compiled program's task hierarchy (conscious, unconscious, control),
//! its events, acknowledges and messages through the Post-office, and the Supervisor with its
//! Task Management Data Base, hosting the rule engine inside conscious tasks.
//!
//! Knows nothing of syntax and nothing of any particular robot: control tasks are reached only
//! through the hardware-interface trait.

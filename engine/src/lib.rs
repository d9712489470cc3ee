//! `prodc-engine`: the Rete matcher, working memory and agenda that run a program's rules.
//!
//! Consumes `prodc-ir`; knows nothing of syntax (no parser, no source text) and nothing of
//! tasks or time (the runtime hosts it inside a conscious task).

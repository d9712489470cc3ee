//! `prodc run FILE --facts FACTS`: the production system alone, on facts from a file, printing
//! the firing trace (CLIPS-style `watch`) and, on request, the partial matches of a rule.

use std::sync::Arc;

use prodc_engine::{Recorder, Session, Strategy, Watch};
use prodc_ir::Program;

/// What `--watch` may name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum WatchItem {
    Facts,
    Rules,
    Activations,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum StrategyName {
    Depth,
    Breadth,
    Lex,
    Mea,
}

pub struct RulesRun<'a> {
    pub program: Program,
    /// Facts to assert after the program's own, in order.
    pub facts: Vec<(prodc_ir::TemplateId, Vec<prodc_ir::Value>)>,
    pub watch: &'a [WatchItem],
    /// Print only what the rules print, and the count: for benchmarks.
    pub quiet: bool,
    pub strategy: StrategyName,
    pub limit: Option<u64>,
    pub matches: Option<&'a str>,
    /// A compiled program's network image: the session is loaded from it, not built.
    pub network: Option<prodc_engine::NetworkImage>,
}

/// Runs the rules and returns the text to print, or an error message.
pub fn run(job: RulesRun<'_>) -> Result<String, String> {
    let program = Arc::new(job.program);
    let mut session = match job.network {
        Some(image) => Session::from_image(program.clone(), image),
        None => Session::new(program.clone()),
    }
    .map_err(|e| e.to_string())?;
    session.set_strategy(match job.strategy {
        StrategyName::Depth => Strategy::Depth,
        StrategyName::Breadth => Strategy::Breadth,
        StrategyName::Lex => Strategy::Lex,
        StrategyName::Mea => Strategy::Mea,
    });
    // Firings are traced unless asked not to: they are what this command is for.
    session.set_watch(Watch {
        facts: job.watch.contains(&WatchItem::Facts),
        rules: !job.quiet,
        activations: job.watch.contains(&WatchItem::Activations),
        focus: false,
        globals: false,
    });
    session.reset().map_err(|e| e.to_string())?;
    for (template, slots) in job.facts {
        session.insert(template, slots).map_err(|e| e.to_string())?;
    }
    let mut effects = Recorder::default();
    let outcome = session.run(job.limit, &mut effects).map_err(|e| e.to_string())?;
    let mut out = session.take_trace_text();
    if job.quiet {
        for e in &effects.0 {
            if let prodc_ir::eval::Effect::Print(line) = e {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    out.push_str(&format!("{} rules fired ({:?})\n", outcome.fired, outcome.reason));
    if let Some(name) = job.matches {
        let id = program.rule_by_name(name).ok_or_else(|| {
            let known: Vec<&str> = program.rules.iter().map(|r| r.name.as_str()).collect();
            format!("no rule `{name}`; the rules are: {}", known.join(", "))
        })?;
        out.push_str(&session.matches(id).to_string());
    }
    Ok(out)
}

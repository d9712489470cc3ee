//! CLIPS's I/O routers for the shell: where `printout` and `format` write, and what `open`,
//! `close`, `read`, `readline`, `remove` and `rename` do. Standard output takes `t` and CLIPS's display routers,
//! `nil` discards, a name `open` gave a file writes to or reads from it, and `read` and
//! `readline` without one read standard input.
//!
//! The engine knows none of this: the lowering makes these functions calls of host functions
//! ([`clips::IO_FUNCTIONS`]), which [`register`] serves for each session the shell builds.

use std::cell::RefCell;
use std::collections::HashMap;
use std::io::{BufRead, Write};
use std::rc::Rc;
use std::sync::Arc;

use prodc_compiler::clips;
use prodc_engine::Session;
use prodc_ir::funcs::{read_token, write_value};
use prodc_ir::{Program, Symbols, Value};

/// The routers beyond standard output, shared by the shell's output and the I/O functions of
/// every session it builds.
#[derive(Default)]
pub struct Routers {
    files: HashMap<String, OpenFile>,
    /// Rule output goes to standard output as it is made, not kept in the shell's output: set
    /// while a streaming shell runs a program that reads standard input, so that a prompt
    /// shows before the program waits for the answer.
    pub direct: bool,
}

enum OpenFile {
    /// A file opened to be read: its whole text, and how far `read` and `readline` got.
    Read {
        text: String,
        at: usize,
    },
    Write(std::fs::File),
}

pub type Shared = Rc<RefCell<Routers>>;

/// Whether `(printout router ...)` shows on standard output.
fn standard(router: &str) -> bool {
    matches!(router, "t" | "stdout" | "wdisplay" | "wdialog" | "werror" | "wwarning" | "wtrace" | "wprompt")
}

/// Sends `printout`'s values to `router`: standard output (into `out`, or straight out while
/// [`Routers::direct`]), a file opened for writing, nowhere for `nil`. Another name gets CLIPS's
/// complaint, on standard output.
pub fn route(out: &mut String, routers: &RefCell<Routers>, router: &str, parts: &[Value], symbols: &Symbols) {
    let mut text = String::new();
    for v in parts {
        write_value(&mut text, v, symbols, false);
    }
    let mut routers = routers.borrow_mut();
    if standard(router) {
        if routers.direct {
            let mut stdout = std::io::stdout().lock();
            let _ = stdout.write_all(out.as_bytes()).and_then(|()| stdout.write_all(text.as_bytes()));
            out.clear();
        } else {
            out.push_str(&text);
        }
        return;
    }
    match routers.files.get_mut(router) {
        Some(OpenFile::Write(file)) => {
            let _ = file.write_all(text.as_bytes());
        }
        _ if router == "nil" => {}
        _ => out.push_str(&format!("[ROUTER1] Logical name {router} was not recognized by any routers\n")),
    }
}

/// Serves the I/O functions `program` calls, in `session`, from `routers`.
pub fn register(session: &mut Session, program: &Arc<Program>, routers: &Shared) {
    for &(name, _) in &clips::IO_FUNCTIONS {
        let (routers, p) = (routers.clone(), program.clone());
        let served = match name {
            "open" => {
                session.register_fn(name, move |args| open(&mut routers.borrow_mut(), args, &p.symbols))
            }
            "close" => {
                session.register_fn(name, move |args| close(&mut routers.borrow_mut(), args, &p.symbols))
            }
            "read" => session.register_fn(name, move |args| read(&routers, args, false, &p.symbols)),
            "readline" => session.register_fn(name, move |args| read(&routers, args, true, &p.symbols)),
            "remove" => session.register_fn(name, move |args| {
                let [file] = args else { return Err("remove takes a file".into()) };
                Ok(truth(std::fs::remove_file(name_of(file, &p.symbols)).is_ok(), &p.symbols))
            }),
            _ => session.register_fn(name, move |args| {
                let [from, to] = args else { return Err("rename takes two files".into()) };
                let done = std::fs::rename(name_of(from, &p.symbols), name_of(to, &p.symbols)).is_ok();
                Ok(truth(done, &p.symbols))
            }),
        };
        served.expect("the program declares it");
    }
}

/// A logical name as a call gives it: a symbol, a string or a number's text.
fn name_of(v: &Value, symbols: &Symbols) -> String {
    let mut name = String::new();
    write_value(&mut name, v, symbols, false);
    name
}

fn truth(b: bool, symbols: &Symbols) -> Value {
    Value::Symbol(symbols.truth(b))
}

/// `(open FILE NAME [MODE])`: `TRUE` when the file opened, else `FALSE`.
fn open(routers: &mut Routers, args: &[Value], symbols: &Symbols) -> Result<Value, String> {
    let [path, name, mode @ ..] = args else { return Err("open takes a file, a name and a mode".into()) };
    let (path, name) = (name_of(path, symbols), name_of(name, symbols));
    let mode = mode.first().map_or("r".to_string(), |m| name_of(m, symbols));
    if !["r", "w", "a", "rb", "wb", "ab"].contains(&mode.as_str()) {
        return Err(
            "[ARGACCES5] Function open expected argument #3 to be of type string with value \"r\", \"w\", \"a\", \"rb\", \"wb\", or \"ab\""
                .into(),
        );
    }
    if routers.files.contains_key(&name) {
        return Err(format!("[IOFUN2] Logical name {name} already in use."));
    }
    let file = match &mode[..1] {
        "r" => std::fs::read_to_string(&path).ok().map(|text| OpenFile::Read { text, at: 0 }),
        "w" => std::fs::File::create(&path).ok().map(OpenFile::Write),
        _ => std::fs::OpenOptions::new().append(true).create(true).open(&path).ok().map(OpenFile::Write),
    };
    let opened = file.is_some();
    if let Some(file) = file {
        routers.files.insert(name, file);
    }
    Ok(truth(opened, symbols))
}

/// `(close [NAME])`: `TRUE` when it closed a file.
fn close(routers: &mut Routers, args: &[Value], symbols: &Symbols) -> Result<Value, String> {
    let closed = match args.first() {
        Some(name) => routers.files.remove(&name_of(name, symbols)).is_some(),
        None => !std::mem::take(&mut routers.files).is_empty(),
    };
    Ok(truth(closed, symbols))
}

/// `(read [NAME])` (a token) and `(readline [NAME])` (a line, as a string): the symbol `EOF` at
/// the end of the input. Standard input (no name, `t` or `stdin`) is read a line at a time, as
/// a terminal gives it: `read` takes the first token of the next line that has one and drops
/// the rest of it. A file is read on from where the last call stopped.
fn read(routers: &RefCell<Routers>, args: &[Value], line: bool, symbols: &Symbols) -> Result<Value, String> {
    let eof = || Value::Symbol(symbols.intern("EOF"));
    let name = args.first().map_or("t".to_string(), |n| name_of(n, symbols));
    if matches!(name.as_str(), "t" | "stdin") {
        if routers.borrow().direct {
            let _ = std::io::stdout().flush();
        }
        let stdin = std::io::stdin();
        let mut lines = stdin.lock();
        loop {
            let mut text = String::new();
            if lines.read_line(&mut text).unwrap_or(0) == 0 {
                return Ok(eof());
            }
            let text = text.strip_suffix('\n').unwrap_or(&text);
            if line {
                return Ok(Value::Str(Arc::from(text)));
            }
            if let Some((value, _)) = read_token(text, symbols) {
                return Ok(value);
            }
        }
    }
    let mut routers = routers.borrow_mut();
    let Some(OpenFile::Read { text, at }) = routers.files.get_mut(&name) else {
        return Err(format!("[ROUTER1] Logical name {name} was not recognized by any routers"));
    };
    let rest = &text[*at..];
    if rest.is_empty() {
        return Ok(eof());
    }
    if line {
        let end = rest.find('\n');
        let value = Value::Str(Arc::from(&rest[..end.unwrap_or(rest.len())]));
        *at += end.map_or(rest.len(), |e| e + 1);
        return Ok(value);
    }
    match read_token(rest, symbols) {
        Some((value, end)) => {
            *at += end;
            Ok(value)
        }
        None => {
            *at = text.len();
            Ok(eof())
        }
    }
}

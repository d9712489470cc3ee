//! A reader for CLIPS deftemplate fact files (`(guest (name n1) (sex m) (hobby h3))`, one fact
//! per parenthesized form), as the Miss Manners data in `shared/bench-data/manners/` is written.
//!
//! Temporary: it exists so the engine can be benchmarked before the CLIPS front end (a pest
//! grammar in `prodc-compiler`, a later issue) exists; that front end will replace it.
//!
//! Slot values are read by the type of the template's slot: ints and floats as numbers, strings
//! quoted or bare, symbols bare (interned into the program's symbol table, which is why the
//! reader takes `&mut Program`: load facts before wrapping the program in an `Arc`), enums by
//! variant name, bools as `TRUE`/`FALSE`/`true`/`false`/`yes`/`no`. Slots not given take
//! the template's defaults.

use std::sync::Arc;

use prodc_ir::{Program, TemplateId, Type, Value};

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("facts line {line}: {message}")]
pub struct ClipsFactsError {
    pub line: usize,
    pub message: String,
}

#[derive(Debug, PartialEq)]
enum Tok<'a> {
    Open,
    Close,
    Atom(&'a str),
    Str(String),
}

fn tokenize(text: &str) -> Result<Vec<(Tok<'_>, usize)>, ClipsFactsError> {
    let mut out = Vec::new();
    let mut line = 1;
    let bytes = text.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        match c {
            b'\n' => {
                line += 1;
                i += 1;
            }
            b';' => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'(' => {
                out.push((Tok::Open, line));
                i += 1;
            }
            b')' => {
                out.push((Tok::Close, line));
                i += 1;
            }
            b'"' => {
                let mut s = String::new();
                i += 1;
                loop {
                    match bytes.get(i) {
                        None => return Err(ClipsFactsError { line, message: "unterminated string".into() }),
                        Some(b'"') => break,
                        Some(b'\\') if i + 1 < bytes.len() => {
                            s.push(bytes[i + 1] as char);
                            i += 2;
                        }
                        Some(_) => {
                            // Copy one UTF-8 character.
                            let ch = text[i..].chars().next().unwrap_or('\u{fffd}');
                            if ch == '\n' {
                                line += 1;
                            }
                            s.push(ch);
                            i += ch.len_utf8();
                        }
                    }
                }
                i += 1;
                out.push((Tok::Str(s), line));
            }
            c if c.is_ascii_whitespace() => i += 1,
            _ => {
                let start = i;
                while i < bytes.len() && !bytes[i].is_ascii_whitespace() && !b"()\";".contains(&bytes[i]) {
                    i += 1;
                }
                out.push((Tok::Atom(&text[start..i]), line));
            }
        }
    }
    Ok(out)
}

fn value(program: &mut Program, ty: Type, tok: &Tok, line: usize) -> Result<Value, ClipsFactsError> {
    let err = |message: String| ClipsFactsError { line, message };
    match (ty, tok) {
        (Type::Str, Tok::Str(s)) => Ok(Value::Str(Arc::from(s.as_str()))),
        (Type::Str, Tok::Atom(a)) => Ok(Value::Str(Arc::from(*a))),
        (_, Tok::Str(s)) => Err(err(format!("unexpected string {s:?}"))),
        (Type::Int, Tok::Atom(a)) => {
            a.parse().map(Value::Int).map_err(|_| err(format!("`{a}` is not an integer")))
        }
        (Type::Float, Tok::Atom(a)) => {
            a.parse().map(Value::Float).map_err(|_| err(format!("`{a}` is not a number")))
        }
        (Type::Bool, Tok::Atom(a)) => match *a {
            "TRUE" | "true" | "yes" => Ok(Value::Bool(true)),
            "FALSE" | "false" | "no" => Ok(Value::Bool(false)),
            _ => Err(err(format!("`{a}` is not a bool"))),
        },
        (Type::Symbol, Tok::Atom(a)) => Ok(Value::Symbol(program.symbols.intern(a))),
        (Type::Enum(e), Tok::Atom(a)) => {
            let def = program.enums.get(e.index()).ok_or_else(|| err("unknown enum".into()))?;
            let v = def
                .variants
                .iter()
                .position(|v| v == a)
                .ok_or_else(|| err(format!("`{a}` is not a variant of `{}`", def.name)))?;
            Ok(Value::Enum(e, v as u16))
        }
        (Type::Vec3, _) => Err(err("vec3 slots are not supported in CLIPS fact files".into())),
        (_, _) => Err(err("expected a value".into())),
    }
}

/// Reads every fact of `text`: the template and all slot values (defaults filled in), in file
/// order, ready for `Session::insert`.
pub fn read_facts(
    text: &str,
    program: &mut Program,
) -> Result<Vec<(TemplateId, Vec<Value>)>, ClipsFactsError> {
    let toks = tokenize(text)?;
    let mut facts = Vec::new();
    let mut i = 0;
    let at = |i: usize| toks.get(i).map(|(t, l)| (t, *l));
    while let Some((tok, line)) = at(i) {
        let err = |message: String| ClipsFactsError { line, message };
        if *tok != Tok::Open {
            return Err(err("expected `(`".into()));
        }
        let Some((Tok::Atom(name), _)) = at(i + 1) else {
            return Err(err("expected a template name".into()));
        };
        let template =
            program.template_by_name(name).ok_or_else(|| err(format!("unknown template `{name}`")))?;
        let mut slots: Vec<Value> =
            program.template(template).slots.iter().map(|s| s.default.clone()).collect();
        i += 2;
        loop {
            match at(i) {
                Some((Tok::Close, _)) => {
                    i += 1;
                    break;
                }
                Some((Tok::Open, line)) => {
                    let Some((Tok::Atom(slot), _)) = at(i + 1) else {
                        return Err(ClipsFactsError { line, message: "expected a slot name".into() });
                    };
                    let t = program.template(template);
                    let slot_id = t.slot_by_name(slot).ok_or_else(|| ClipsFactsError {
                        line,
                        message: format!("template `{}` has no slot `{slot}`", t.name),
                    })?;
                    let ty = t.slots[slot_id.index()].ty;
                    let Some((v, vline)) = at(i + 2) else {
                        return Err(ClipsFactsError { line, message: "expected a value".into() });
                    };
                    slots[slot_id.index()] = value(program, ty, v, vline)?;
                    if !matches!(at(i + 3), Some((Tok::Close, _))) {
                        return Err(ClipsFactsError {
                            line,
                            message: format!("expected `)` after slot `{slot}`"),
                        });
                    }
                    i += 4;
                }
                Some((_, line)) => {
                    return Err(ClipsFactsError { line, message: "expected `(slot value)`".into() });
                }
                None => return Err(err("unterminated fact".into())),
            }
        }
        facts.push((template, slots));
    }
    Ok(facts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use prodc_ir::{EnumDef, SlotDef, Span, Template};

    fn program() -> Program {
        let mut p = Program::default();
        p.enums.push(EnumDef {
            name: "State".into(),
            doc: None,
            variants: vec!["start".into(), "done".into()],
            span: Span::default(),
        });
        let slot = |name: &str, ty: Type, default: Value| SlotDef {
            name: name.into(),
            ty,
            default,
            span: Span::default(),
        };
        let nil = Value::Symbol(p.symbols.intern("nil"));
        p.templates.push(Template {
            name: "guest".into(),
            doc: None,
            slots: vec![
                slot("name", Type::Symbol, nil),
                slot("seat", Type::Int, Value::Int(0)),
                slot("label", Type::Str, Value::Str(Arc::from(""))),
                slot("ok", Type::Bool, Value::Bool(false)),
                slot("state", Type::Enum(prodc_ir::EnumId(0)), Value::Enum(prodc_ir::EnumId(0), 0)),
                slot("w", Type::Float, Value::Float(0.0)),
            ],
            views: Vec::new(),
            segments: None,
            span: Span::default(),
        });
        p
    }

    #[test]
    fn reads_every_slot_type_with_defaults_and_comments() {
        let mut p = program();
        let text = "; a comment\n(guest (name n1) (seat 3))\n(guest (label \"a \\\"b\\\"\") (ok TRUE) (state done) (w 2.5))\n";
        let facts = read_facts(text, &mut p).expect("reads");
        let n1 = Value::Symbol(p.symbols.get("n1").expect("interned"));
        let nil = Value::Symbol(p.symbols.get("nil").expect("interned"));
        let e = prodc_ir::EnumId(0);
        assert_eq!(
            facts,
            vec![
                (
                    TemplateId(0),
                    vec![
                        n1,
                        Value::Int(3),
                        Value::Str(Arc::from("")),
                        Value::Bool(false),
                        Value::Enum(e, 0),
                        Value::Float(0.0)
                    ]
                ),
                (
                    TemplateId(0),
                    vec![
                        nil,
                        Value::Int(0),
                        Value::Str(Arc::from("a \"b\"")),
                        Value::Bool(true),
                        Value::Enum(e, 1),
                        Value::Float(2.5)
                    ]
                ),
            ]
        );
    }

    #[test]
    fn errors_say_the_line() {
        let cases = [
            ("(guest (seat x))", "facts line 1: `x` is not an integer"),
            ("\n(visitor (name a))", "facts line 2: unknown template `visitor`"),
            ("(guest (nam a))", "facts line 1: template `guest` has no slot `nam`"),
            ("(guest (state later))", "facts line 1: `later` is not a variant of `State`"),
            ("(guest (name a)", "facts line 1: unterminated fact"),
            ("(guest (name a b))", "facts line 1: expected `)` after slot `name`"),
            ("guest", "facts line 1: expected `(`"),
            ("(guest (label \"open", "facts line 1: unterminated string"),
        ];
        for (text, message) in cases {
            let err = read_facts(text, &mut program()).expect_err(text);
            assert_eq!(err.to_string(), message, "{text}");
        }
    }
}

//! Codes reported by the CLIPS front end (P07xx).

use crate::diag::CodeInfo;

pub static CODES: &[CodeInfo] = &[
    CodeInfo {
        code: "P0701",
        title: "CLIPS syntax error",
        explanation: "\
The text does not follow CLIPS 6 syntax. The message says what was expected at that point: a
construct, a symbol, a conditional element, `=>`, a closing parenthesis...

    (defrule r
       (guest (name ?n)
       =>                       ; error: the pattern above is missing its `)`
       (printout t ?n crlf))

After an error the parser skips to the next line that starts with `(`, so later mistakes are
still reported.",
    },
    CodeInfo {
        code: "P0702",
        title: "CLIPS literal out of range",
        explanation: "\
A number that does not fit in 64 bits (an integer beyond ±9223372036854775807, a float beyond
±1.8e308) cannot be represented.

    (assert (count (c 99999999999999999999)))    ; error

Fix: use a smaller number, or a float for large magnitudes.",
    },
    CodeInfo {
        code: "P0703",
        title: "a command in a CLIPS program file",
        explanation: "\
A `.clp` program holds constructs only, as CLIPS's `load` requires; commands such as `(reset)`,
`(run)` or `(facts)` belong in a batch file, which `prodc batch FILE.bat` executes.

    (defrule hello => (printout t \"hi\" crlf))
    (reset)                                        ; error in a .clp file

Fix: move the commands into a `.bat` file that `(load ...)`s the program.",
    },
    CodeInfo {
        code: "P0704",
        title: "unsupported CLIPS construct",
        explanation: "\
prodc runs CLIPS's rule language (deftemplate, deffacts, defrule, defglobal, deffunction,
defmodule) in its own engine. COOL (`defclass`, `definstances`, `defmessage-handler`) and generic
functions (`defgeneric`, `defmethod`) are not supported; rather than run such a program
differently from CLIPS, prodc refuses it and names the construct.

    (defclass POINT (is-a USER) (slot x))          ; error

Fix: model objects as templates and facts.",
    },
];

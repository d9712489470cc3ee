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
±1.8e308) cannot be represented. An integer is a warning, as in CLIPS, and reads as the nearest
that fits (CLIPS's `[SCANNER1] WARNING: Over or underflow of long long integer.`); a float is an
error.

    (assert (count (c 99999999999999999999)))    ; warning: read as 9223372036854775807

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
    CodeInfo {
        code: "P0705",
        title: "CLIPS feature not supported yet",
        explanation: "\
The program uses a part of CLIPS that prodc's front end does not lower yet: deffunction calls
inside patterns that cannot be inlined, `set-current-module` inside a rule, the value of an
`assert` of several facts, the `random` strategy. Rather than run the program differently from
CLIPS, prodc refuses it and says where.

    (deffunction big (?x) (bind ?y (* ?x 2)) (> ?y 10))
    (defrule r (n ?x&:(big ?x)) => (printout t ?x crlf))    ; not inlined: two actions

Fix: rewrite that part (a `test` CE, or a one-expression deffunction), or run it in CLIPS.",
    },
    CodeInfo {
        code: "P0706",
        title: "CLIPS construct defined twice",
        explanation: "\
A deftemplate is defined twice in the same environment. CLIPS refuses to redefine a template
that facts or rules use; prodc refuses any redefinition.

    (deftemplate point (slot x))
    (deftemplate point (slot y))     ; error

Fix: give the second template another name, or `(clear)` first.",
    },
    CodeInfo {
        code: "P0707",
        title: "CLIPS value that must be constant",
        explanation: "\
A slot default, a salience, a deffacts fact or a global's initial value is evaluated when it is
defined, so it cannot use rule variables or call deffunctions, and its evaluation must succeed.

    (defrule r (declare (salience ?x)) => )     ; error: ?x is not bound here

Fix: use a literal, a global, or a function of literals.",
    },
    CodeInfo {
        code: "P0708",
        title: "CLIPS pattern or fact does not fit its template",
        explanation: "\
A pattern, `assert`, `modify` or `duplicate` names a slot the deftemplate lacks, gives a
single-field slot several values, or uses slots on an ordered fact (or fields on a deftemplate).

    (deftemplate person (slot name))
    (defrule r (person (age ?a)) => )            ; error: no slot `age`

Fix: use the template's slot names; declare `multislot` for several values.",
    },
    CodeInfo {
        code: "P0709",
        title: "CLIPS variable not bound",
        explanation: "\
A variable is used before any pattern or `bind` gives it a value, a `~?x` negates a variable
not bound yet, a `retract` or `modify` names a variable that is not a fact address, or a global
is used without a defglobal.

    (defrule r (a ?x) => (printout t ?y crlf))   ; error: ?y is not bound

Fix: bind the variable in an earlier pattern (`?f <- (pattern)` for a fact address), or define
the global.",
    },
    CodeInfo {
        code: "P0710",
        title: "CLIPS function or action used wrongly",
        explanation: "\
A call has the wrong number of arguments, or the wrong kind of argument where CLIPS needs a
particular form: a logical name for `printout`, a variable for `bind`, `(?var start end)` for
`loop-for-count`, `(slot value)` in `assert` of a deftemplate fact.

    (printout \"x\" crlf)           ; error: the first argument is the logical name, like t

Fix: follow the form the message gives.",
    },
    CodeInfo {
        code: "P0711",
        title: "unknown CLIPS function",
        explanation: "\
The call names neither a function prodc implements nor a deffunction defined before the call.
As in CLIPS, a deffunction must be defined before the rules and functions that call it.

    (defrule r => (printout t (squar 3) crlf))   ; error: did you mean a deffunction `square`?

Fix: check the spelling, or define the deffunction earlier in the file.",
    },
    CodeInfo {
        code: "P0712",
        title: "CLIPS module not defined, or construct not visible in it",
        explanation: "\
A name is qualified with a module no defmodule defined (`M::rule`, `(focus M)`, `(import M
...)`), or a rule or fact in one module uses a deftemplate of another module that the other
module does not export or this module does not import.

    (defmodule A)
    (deftemplate A::sensor (slot v))
    (defmodule B)
    (defrule B::r (sensor (v ?v)) => )   ; error: `sensor` is A's and B does not import it

Fix: define the module first; export the template from its module (`(export deftemplate
sensor)`) and import it where it is used (`(import A deftemplate sensor)`).",
    },
];

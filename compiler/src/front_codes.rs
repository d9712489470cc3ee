//! Codes reported by the front end: syntax (P01xx), names (P02xx), types and variables (P03xx).

use crate::diag::CodeInfo;

macro_rules! codes {
    ($($code:literal, $title:literal, $text:literal;)*) => {
        pub static CODES: &[CodeInfo] = &[$(CodeInfo { code: $code, title: $title, explanation: $text }),*];
    };
}

codes! {
"P0101", "syntax error",
"The text does not follow the grammar of `.rules` files. The message says what the parser
expected at that point, in words: a keyword, a name, an expression, `;`...

    rule reach {
        when vision { hand: separate }
        then send Reach to MOVE      // error: expected `;`
    }

Every action ends with `;`. After an error the parser skips to the next line that starts,
unindented, with an item keyword (`rule`, `task`, `template`, ...), so later mistakes are still
reported. See docs/language.md for the grammar.";

"P0102", "invalid literal",
"A number, duration or string literal cannot be read: an integer beyond 64 bits, a float that is
not finite, a salience beyond 32 bits, an unknown escape in a string.

    template t { n: int = 99999999999999999999 }   // error: too large

Write large numbers as floats (`1e20`); the string escapes are \\n, \\t, \\r, \\\" and \\\\.";

"P0201", "duplicate definition",
"Two items of one kind have the same name: two templates, two rules, two states of one task, two
slots of one template, two variants of one enum...

    template vision { hand: Overlap }
    template vision { finger: Contact }   // error: defined twice

Names must be unique within their kind (and slots within their template). Rename one.";

"P0202", "unknown template or enum",
"A pattern, `insert`, `rewrite` or fact names a template that is not declared, or `Enum::variant`
names an enum that is not declared.

    rule r { when visoin { } then halt; }   // error: unknown template `visoin`

Declare it (`template visoin { ... }`) or fix the spelling; the help line suggests the closest
declared name.";

"P0203", "unknown slot or field",
"A constraint, `insert`, `modify`, `rewrite` or signal names a slot its template (or a field its
event, ack or message) does not have; or a vector component other than `x`, `y`, `z`.

    template vision { hand: Overlap }
    rule r { when vision { hnad: overlap } then halt; }   // error: no slot `hnad`

The help line lists the slots or suggests the closest one.";

"P0204", "unknown enum variant",
"A bare name where an enum value is expected is not one of the enum's variants.

    enum Overlap { overlap, separate }
    rule r { when vision { hand: overlapp } then halt; }   // error

Use one of the listed variants.";

"P0205", "unknown task",
"`send ... to TASK`, `parent`, `children` names a task that is not declared.

    rule r { when vision { } then send Lock to LOOOK; }   // error: unknown task

Declare the task or fix the name.";

"P0206", "unknown state",
"A transition's target or `initial` names a state the task does not have.

    state Idle { on Lock -> Lokc; }   // error: unknown state `Lokc`

States are per task; the help suggests the closest state of the same task.";

"P0207", "unknown event",
"A `send`, `accepts`, `on EVENT` or `on timeout EVENT` names an event that is not declared.

    event Lock;
    state Idle { on Lokc -> Lock; }   // error

Declare it with `event Name { fields } -> AckName;`.";

"P0208", "unknown ack",
"An `ack`, `on ack` or an event's `-> Ack` names an acknowledge that is not declared.

    event Lock -> LockAck;   // error if there is no `ack LockAck;`

Declare it with `ack Name { fields }`.";

"P0209", "unknown message",
"A `post`, `posts`, `register` or `on message` names a message that is not declared.

    task TOP { level conscious; register Seen; }   // error if there is no `message Seen`

Declare it with `message Name { fields }`.";

"P0210", "unknown function",
"A call names a function that is neither built in (`vec abs min max sqrt norm dist int float`)
nor declared with `extern fn`; or `call` names a built-in, which has no effect to call for.

    test(reachble(?p))   // error: unknown function

Declare host functions: `extern fn reachable(p: vec3) -> bool;`.";

"P0211", "unknown type",
"A slot, field, parameter or variable has a type that is neither a built-in type (`int`, `float`,
`bool`, `string`, `symbol`, `vec3`) nor a declared enum.

    template t { n: integer }   // error: unknown type `integer`";

"P0212", "unknown task variable",
"`self.name` or `set self.name = ...` names a variable the task does not declare, or is used
outside a task.

    task MOVE { level unconscious; var target: vec3; on Go { set self.traget = data.pos; } }

Declare task variables with `var name: type = value;`.";

"P0213", "no such data",
"`data.field` reads the signal that triggered a transition, handler or state entry. It is an error
when no signal triggers this point (the initial state, `after`, `done`, a rule), or when one of the
signals that lead here lacks the field.

    primitive Lock { entry { send Observe { at: data.target } to EYECNT; } }

Every transition into `Lock` must carry a signal with a field `target` of one type.";

"P0214", "ambiguous name",
"A bare name in an expression is read as a symbol or an enum variant by the type the context
expects; here nothing tells which.

    print overlap;   // error: symbol or variant?

Write `Overlap::overlap` for the variant.";

"P0215", "slot given twice",
"An `insert`, `modify`, `rewrite`, fact or signal gives one slot or field twice.

    insert vision { hand: overlap, hand: separate };   // error

Give each slot once.";

"P0216", "missing task level",
"Every task declares its level: `conscious` (planning, sequencing, error recovery: the production
system lives here), `unconscious` (routine work) or `control` (the hardware).

    task LOOK { parent TOP; }   // error: no level

Add `level unconscious;`.";

"P0217", "task member declared twice",
"`level`, `parent`, `restart`, `binding` and `initial` may appear once per task.

    task LOOK { level unconscious; level control; }   // error";

"P0218", "wrong kind of signal",
"An event, ack or message was used where another kind is needed: `send` takes an event, `ack` an
ack, `post` a message; `on X` an event, `on ack X` an ack, `on message X` a message.

    ack LockAck;
    rule r { when vision { } then send LockAck to LOOK; }   // error: an ack, not an event";

"P0301", "type mismatch",
"A value has a type other than the one its place needs: a slot constraint, an argument, an
assignment, an operator's operand. Ints widen to floats; nothing else converts.

    template vision { height: float }
    rule r { when vision { height: true } then halt; }   // error: expected `float`, found `bool`

Enum and bool slots compare only with `:`, `==` and `!=`.";

"P0302", "unbound variable",
"A variable is used before any pattern binds it: in a comparison, a `test`, or an action; or a
`?variable` is used outside a rule.

    rule r { when vision { height > ?h } then halt; }   // error: `?h` is not bound

Bind variables with `slot: ?h` in an earlier pattern (or earlier in the same pattern).";

"P0303", "variable local to `not` or `exists`",
"A variable first bound inside a `not` or `exists` exists only inside it: outside, no fact gave it
a value.

    when
        not obstacle { at: ?p }
        target { pos: ?p }        // error: `?p` was bound inside the `not`

Bind the variable in a positive pattern before the group; the group then joins on it.";

"P0304", "fact variable misuse",
"A fact variable (`?f <- pattern`) is used as a value, a value variable is used with `modify` or
`retract`, a fact is bound inside `not`/`exists`, or a fact variable is bound twice.

    when ?v <- vision { }
    then print ?v;   // error: a fact, not a value";

"P0305", "constant evaluation failed",
"A constant expression (a default, an initial value, a fact's slot) cannot be evaluated, for
example a division by zero, or it calls a host function.

    template t { x: int = 1 / 0 }   // error: division by zero";

"P0306", "wrong number of arguments",
"A call gives a function more or fewer arguments than it takes.

    test(dist(?p) < 0.1)   // error: `dist` takes 2 arguments";

"P0307", "constant test",
"A `test` whose expression is a constant either never lets the rule fire or is useless.

    when test(1 > 2)   // warning: never holds";

"P0310", "working-memory action outside a conscious task",
"`insert` and `rewrite` change a production system's working memory, which only conscious tasks
have (the paper's Fig. 7: the production system is embedded in the conscious task).

    task LOOK { level unconscious; on message Seen { rewrite vision { seen: true }; } }   // error

Have LOOK post a message, and let the conscious task that registered for it rewrite the fact.";
}

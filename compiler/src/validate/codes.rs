//! The validator's codes and their long explanations (`prodc explain CODE`).

use crate::diag::CodeInfo;

/// Codes reported by the validator, in order.
pub static CODES: &[CodeInfo] = &[
    CodeInfo {
        code: "P0400",
        title: "malformed program: a handle points at nothing",
        explanation: "\
The program handed to the validator refers to a task, state, signal, template, slot, rule,
table or enum variant that does not exist. Programs lowered from source by `prodc check` never
do this: the error means that a tool that builds or edits the IR directly made a mistake.

The validator reports this alone and checks nothing else, since every other check follows
those references.

Fix: repair the tool that produced the IR.",
    },
    CodeInfo {
        code: "P0401",
        title: "task has states but no initial state",
        explanation: "\
A task with a state machine must say which state it starts in.

    task LOOK {
        level unconscious;
        state Idle { on Lock -> Lock; }
        primitive Lock { entry { send ObservationStart { } to EYECNT; } done -> Idle; }
    }

Fix: add `initial Idle;` to the task.",
    },
    CodeInfo {
        code: "P0402",
        title: "unreachable state",
        explanation: "\
No chain of transitions leads from the task's initial state to this state, so it never runs.
Every transition counts, whatever its trigger or guard.

    initial Idle;
    state Idle { on Lock -> Lock; }
    primitive Lock { done -> Idle; }
    primitive Analyze { done -> Idle; }   // nothing goes to Analyze

Fix: add a transition to it (`on Analyze -> Analyze;` in Idle), or remove the state.",
    },
    CodeInfo {
        code: "P0403",
        title: "state with no way out",
        explanation: "\
A reachable state other than the initial one has no transitions: once the task enters it, it
stays there for ever, and task-level handlers cannot move it. A primitive task (Fig. 6 of the
paper) should return to the idle state when its work is done.

    initial Idle;
    state Idle { on Lock -> TermL; }
    primitive TermL { entry { ack LockAck { }; } }   // never returns to Idle

Fix: add a transition, e.g. `done -> Idle;`.",
    },
    CodeInfo {
        code: "P0404",
        title: "event sent to a task that never handles it",
        explanation: "\
A `send E to T` whose receiver T has no `on E` transition in any state, no task-level `on E`
handler, and (for a control task) does not list E in `accepts`. The event would be dropped.

    task EYECNT { level control; accepts ObservationStart; }
    ... send ObservationEnd { } to EYECNT;    // EYECNT does not accept it

Fix: add `ObservationEnd` to EYECNT's `accepts`, a transition `on ObservationEnd -> S;` to a
task with states, or send the event the receiver expects.",
    },
    CodeInfo {
        code: "P0405",
        title: "ack awaited but never sent",
        explanation: "\
A task waits for `on ack A`, but none of the tasks it sends events to ever answers with A: no
receiver has an `ack A { };` action, and no control receiver (which acknowledges implicitly
every event it accepts, with the event's declared ack) accepts an event declared `-> A`.

This is a warning, not an error: the program keeps the communication rule, but the transition
is dead and the task waits in vain, like code in an unreachable state.

    event ObservationStart { } -> ObservationStarted;
    ack ObservationStarted { }
    ack Started { }
    task LOOK { ...
        primitive Lock {
            entry { send ObservationStart { } to EYECNT; }
            on ack Started -> TermL;            // EYECNT answers ObservationStarted
        }
    }

Fix: wait for the ack the event declares (`on ack ObservationStarted -> TermL;`), or make the
receiver answer with `ack Started { };`.",
    },
    CodeInfo {
        code: "P0406",
        title: "`on timeout` for an event without a timeout",
        explanation: "\
`on timeout E` fires when the receiver of E has not acknowledged it within E's declared
timeout. An event declared without `timeout` never times out, so the transition never fires.

    event Lock { } -> LockAck;          // no timeout
    ... on timeout Lock -> Idle;

Fix: declare the timeout, `event Lock { } -> LockAck timeout 2s;` (a timeout needs an ack to
wait for), or remove the transition.",
    },
    CodeInfo {
        code: "P0407",
        title: "`on timeout` for an event the task never sends",
        explanation: "\
Only the sender of an event gets its timeout. A task that waits for `on timeout E` but has no
`send E ... to ...` anywhere (states, handlers or its rules) never receives it.

    task LOOK { ... primitive Lock { on timeout Analyze -> Idle; } }   // LOOK never sends Analyze

Fix: name the event this task sends (`on timeout ObservationStart -> Idle;`).",
    },
    CodeInfo {
        code: "P0408",
        title: "`after 0ms`",
        explanation: "\
A timer of zero fires as soon as the state is entered, which is what `done` says.

    primitive TermL { entry { ack LockAck { }; } after 0ms -> Idle; }

Fix: write `done -> Idle;`, or give the timer a real duration.",
    },
    CodeInfo {
        code: "P0409",
        title: "transition shadowed by an unguarded `done`",
        explanation: "\
A `done` transition without a guard is taken as soon as the state's entry actions have run, so
no other transition of the state (events, acks, timers, later `done`s) can ever fire.

    primitive Lock {
        entry { send ObservationStart { } to EYECNT; }
        done -> Idle;
        on ack ObservationStarted -> TermL;     // never taken
    }

Fix: give `done` a guard (`done if self.ready -> Idle;`), or move the other transitions to a
state that waits.",
    },
    CodeInfo {
        code: "P0410",
        title: "`on failed T` for a task that is not a child",
        explanation: "\
The Supervisor tells a task's parent when the task fails, and only its parent: `on failed T`
in any other task can never fire.

    task TOP { level conscious; children LOOK;
        on failed EYECNT { print \"eye down\"; }   // EYECNT is LOOK's child, not TOP's
    }

Fix: handle the failure in the parent (here LOOK, which may then tell TOP through an ack it
withholds or a message), or name one of the task's own children.",
    },
    CodeInfo {
        code: "P0501",
        title: "event sent outside the communication rule",
        explanation: "\
The communication rule of the paper (Sec. II-B): a task sends events only to its own children
and to tasks of its own level. This keeps traffic linear in the number of tasks. The sender of
an action is the task whose state, transition or handler holds it, or the task whose production
system holds the rule.

    task TOP { level conscious; children LOOK; }
    task LOOK { level unconscious; parent TOP; children EYECNT; ... }
    task EYECNT { level control; parent LOOK; ... }
    // in TOP: send ObservationStart { } to EYECNT;   EYECNT is LOOK's child, not TOP's

Fix: send to the child in between (TOP -> LOOK, then LOOK -> EYECNT). To tell a task above,
post a message it registers for.",
    },
    CodeInfo {
        code: "P0502",
        title: "send, ack or post in a rule that belongs to no task",
        explanation: "\
Events, acknowledges and messages travel between tasks; a top-level rule (outside any task) has
no task to send from.

    rule go { when vision { hand: separate } then send Reach { } to MOVE; }   // top level

Fix: move the rule into the conscious task whose production system should run it.",
    },
    CodeInfo {
        code: "P0503",
        title: "ack that answers no event the task accepts",
        explanation: "\
An acknowledge goes back to the sender of the event being handled, so `ack A` is allowed only
in a task that accepts some event declared `-> A`.

    event Lock { } -> LockAck;
    ack LockAck { }
    ack AnalyzeAck { }
    task LOOK { ... state Idle { on Lock -> TermL; }
        primitive TermL { entry { ack AnalyzeAck { }; } done -> Idle; } }   // LOOK accepts no event -> AnalyzeAck

Fix: answer with the ack the event declares (`ack LockAck { };`), or accept the event whose ack
this is.",
    },
    CodeInfo {
        code: "P0504",
        title: "message posted without `posts`",
        explanation: "\
A task declares the messages it may hand to the Post-office with `posts`; `post M` in a task
that does not list M is an error.

    task EYECNT { level control; accepts ObservationStart; }
    ... post Seen { pos: data.target };     // in a task without `posts Seen;`

Fix: add `posts Seen;` to the task.",
    },
    CodeInfo {
        code: "P0505",
        title: "registration for a message no descendant posts",
        explanation: "\
Messages travel upward only: the Post-office delivers a message to the ancestors of its poster
that registered for it. A task that registers for a message that only tasks outside its own
subtree post never receives it.

    task TOP { level conscious; children LOOK, CATCH; }
    task LOOK { level unconscious; parent TOP; register Gripped; }   // CATCH posts Gripped
    task CATCH { level unconscious; parent TOP; posts Gripped; }

Fix: register in an ancestor of the poster (`register Gripped;` in TOP), or send an event
between tasks of the same level instead.",
    },
    CodeInfo {
        code: "P0506",
        title: "registration for a message nobody posts",
        explanation: "\
A task registers for a message at the Post-office, but no task declares `posts` for it or has a
`post` action for it.

    task LOOK { level unconscious; register Seen; }    // no task posts Seen

Fix: add `posts Seen;` to the descendant that produces it, or remove the registration.",
    },
    CodeInfo {
        code: "P0507",
        title: "posted message that is lost",
        explanation: "\
A task posts a message (or declares it in `posts`) but no ancestor of it registers for it at the
Post-office: nobody ever receives it.

    task LOOK { level unconscious; children EYECNT; }   // no `register Seen;`
    task EYECNT { level control; parent LOOK; posts Seen; }

Fix: add `register Seen;` to the parent (or another ancestor) that needs it.",
    },
    CodeInfo {
        code: "P0508",
        title: "`on message` without a registration",
        explanation: "\
The Post-office delivers a message only to tasks that registered for it, so `on message M` in a
task that does not `register M;` never fires.

    task LOOK { level unconscious; on message Seen { set self.target = data.pos; } }

Fix: add `register Seen;` to the task.",
    },
    CodeInfo {
        code: "P0510",
        title: "task with more than one parent",
        explanation: "\
In the paper's hierarchy a parent has many children and a child exactly one parent. Here two
tasks are named as the parent of one: both list it among their `children`, or one lists it and
its own `parent` names the other.

    task MOVE { level unconscious; children ARMCNT; }
    task CATCH { level unconscious; children ARMCNT, FINGCNT; }

Fix: keep one link; to let the other task use the child, send events to the child's parent, or
to a task of its own level.",
    },
    CodeInfo {
        code: "P0511",
        title: "`parent` and `children` disagree",
        explanation: "\
A task's `parent` and its parent's `children` list must name the same link: a task names a
parent that does not list it, or is listed by a task it does not name as its parent.

    task TOP { level conscious; children LOOK; }
    task LOOK { level unconscious; parent MOVE; }

Fix: make both sides agree (here `parent TOP;`, or list LOOK in MOVE's children instead).",
    },
    CodeInfo {
        code: "P0512",
        title: "cycle in the task hierarchy",
        explanation: "\
Following parents from a task leads back to it: the hierarchy must be a tree.

    task TOP { level conscious; parent LOOK; children LOOK; }
    task LOOK { level conscious; parent TOP; children TOP; }

Fix: remove one link of the cycle; the root task has no parent.",
    },
    CodeInfo {
        code: "P0513",
        title: "child above its parent's level",
        explanation: "\
Levels go down the hierarchy: conscious > unconscious > control. A child's level must be the
same as its parent's or lower; a control task cannot have an unconscious or conscious child,
nor an unconscious task a conscious one.

    task ARMCNT { level control; children MOVE; }
    task MOVE { level unconscious; parent ARMCNT; }

Fix: swap the two tasks' places (MOVE the parent of ARMCNT), or change a level.",
    },
    CodeInfo {
        code: "P0514",
        title: "production rules outside a conscious task",
        explanation: "\
The production system lives inside conscious tasks (Sec. II-D: the planning by production rules
is embedded in the conscious task). Rules or tables inside an unconscious or control task are an
error.

    task MOVE { level unconscious; rule home { when vision { hand: separate } then ... } }

Fix: move the rule into the conscious task (TOP), which commands MOVE by events.",
    },
    CodeInfo {
        code: "P0601",
        title: "overlapping rules",
        explanation: "\
Two rules of the same salience in the same production system (the same task, or both at the
top level) fire on the same facts, so which one runs is left to the conflict resolution
strategy. The note gives witness facts, one per template, on which both fire.

The check is sound: it reports only certain overlaps. Both rules must consist of positive
patterns, each template at most once per rule, with constraints that are variable bindings or
`==` / `!=` against constants (of enum and bool slots; `==` of any type), and of `not`s; for
every template both match, the constraints must leave a common value for every slot; and each
`not` must name a template neither rule matches (the witness then holds no fact of it). Rules
with joins, order comparisons, `test` or `exists` are not analysed: they may overlap unseen.

Table 1 of the paper gives Move and Put down the same sensor state:

    rule move     { when vision { hand: overlap, object: moving, destination: true }
                         wrist { reaction: true } finger { reaction: true } then ... }
    rule put_down { when vision { hand: overlap, object: moving, destination: true }
                         wrist { reaction: true } finger { reaction: true } then ... }

Fix: tell the rules apart with one more sensor fact (e.g. whether the table supports the
object), or give one a higher salience.",
    },
    CodeInfo {
        code: "P0602",
        title: "decision table with uncovered combinations",
        explanation: "\
The rules of a `table` are meant to cover every combination of the enum and bool slot values
they test. The dimensions are the enum and bool slots that some rule of the table compares with
a constant (`==` or `!=`) in a positive pattern; a combination stands for one fact per template.
A rule covers the combinations its constant constraints allow, whatever else it tests. The
combinations no rule covers are listed (the first 16, then a count).

    enum Overlap { overlap, separate }
    template vision { hand: Overlap, moving: bool }
    table next {
        rule home  { when vision { hand: separate } then ... }
        rule grasp { when vision { hand: overlap, moving: false } then ... }
    }
    // uncovered: vision { hand: overlap, moving: true }

Fix: add a rule for each uncovered combination, or a catch-all rule of lower salience.",
    },
    CodeInfo {
        code: "P0603",
        title: "pattern that no fact can match",
        explanation: "\
The constant constraints of one pattern on one slot leave no value, so the rule never fires.

    rule odd { when vision { hand: overlap, hand != overlap } then ... }

Fix: drop one of the conflicting constraints.",
    },
];

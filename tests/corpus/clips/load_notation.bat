; load_notation: `load`'s join notation for rules without conditions (the first one makes the
; join they all start from) and its warning when MAIN is defined again
(load "load_notation.clp")
(reset)
(assert (go))
(focus OTHER)
(run)
(clear)
(load "load_notation.clp")
(exit)

; strategy_forall: the same program under depth, lex and mea. Under lex and mea a forall (a `not`
; of a group) counts as a condition with time tag 0: an activation with it is more recent than
; one of its first pattern alone
(load "strategy_forall.clp")
(reset)
(run)
(facts)
(set-strategy lex)
(reset)
(run)
(facts)
(set-strategy mea)
(reset)
(run)
(facts)
(exit)

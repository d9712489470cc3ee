; Expressions that fail while facts are matched in the join network: CLIPS names the join's
; pattern and rule ([DRIVE1]), counts the test as failed, and goes on at the top level; in a
; rule's actions the firing stops there ([PRCCODE4]) and so does the run.
(defrule r1 (a ?x) (b ?y) (test (> ?x ?y)) => (printout t "r1 " ?x " " ?y crlf))
(defrule r2 (a ?x) (not (c ?z&:(> ?z ?x))) => (printout t "r2 " ?x crlf))
(defrule r3 (a ?x) (d ?y&:(< ?y ?x)) => (printout t "r3 " ?y crlf))
(defrule r4 (go) => (assert (b foo)) (printout t "not printed" crlf))
(assert (a 1))
(assert (b 0))
(assert (c x))
(assert (c 0))
(assert (b bar))
(assert (d 0) (d zz))
(agenda)
(assert (go))
(run)
(agenda)
(run)
(exit)

; The facts a rule with logical CEs asserts are supported by the partial match of those CEs:
; retracting a fact the rule matched past them leaves the support, retracting one of them
; takes it.
(defrule r (logical ?f <- (a)) => (retract ?f) (printout t "r " (assert (b)) crlf))
(defrule s (logical (c)) ?g <- (d) => (retract ?g) (printout t "s " (assert (e)) crlf))
(defrule t (logical (c) ?h <- (k)) (m) => (retract ?h) (printout t "t " (assert (n)) crlf))
(watch facts)
(assert (a))
(assert (c) (d))
(run)
(assert (k) (m))
(run)
(facts)
(retract 2)
(facts)
(exit)

; (reset) in a rule's actions: the facts go (the rule's own too), the deffacts come back with
; fact indices from 0, globals are reset, and the rule's later actions run.
(defglobal ?*g* = 0)
(deffacts d (count 0))
(defrule step ?f <- (count ?n&:(< ?n 3)) => (retract ?f) (bind ?*g* (+ ?*g* 1)) (assert (count (+ ?n 1))))
(defrule again
   ?f <- (count 3)
   (not (done))
   =>
   (printout t "reset at " ?*g* crlf)
   (reset)
   (printout t "after reset " ?*g* " " ?f crlf)
   (assert (done)))
(defrule fin (done) (count 0) => (printout t "fin" crlf))
(reset)
(run)
(facts)
(exit)

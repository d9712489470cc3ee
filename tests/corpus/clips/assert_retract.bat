; assert and retract from the RHS and the top level; retract of several facts; retract *
(deftemplate counter (slot n))
(defrule spawn
   ?f <- (spawn ?n&:(> ?n 0))
   =>
   (retract ?f)
   (assert (child ?n) (spawn (- ?n 1))))
(defrule cleanup
   (declare (salience -5))
   ?c <- (child ?n&:(evenp ?n))
   =>
   (retract ?c)
   (printout t "removed child " ?n crlf))
(reset)
(assert (spawn 5))
(run)
(facts)
(progn (bind ?f (assert (counter (n 1))))
       (printout t "asserted fact index " (fact-index ?f) crlf)
       (retract ?f))
(assert (x) (y) (z))
(facts)
(retract 13 14)
(facts)
(retract *)
(facts)
(printout t "-- empty (facts) above printed nothing" crlf)
(exit)

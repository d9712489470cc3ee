; run-time type error: (+ a 1) inside a rule RHS; CLIPS prints the error and halts the run
(defrule bad
   (value ?v)
   =>
   (printout t "before the error" crlf)
   (printout t (+ ?v 1) crlf)
   (printout t "after the error in the same RHS" crlf))
(defrule later (declare (salience -1)) (value ?v) => (printout t "later rule " ?v crlf))
(reset)
(assert (value a))
(run)
(printout t "-- agenda after the error:" crlf)
(agenda)
(printout t "top level: " (+ a 1) crlf)
(printout t "still running" crlf)
(exit)

; return from a deffunction (with and without value), halt inside a rule stops the run, run resumes
(deffunction early (?x) (if (> ?x 0) then (return pos)) (printout t "(not positive) ") neg)
(deffunction nothing () (return))
(printout t (early 5) " " (early -1) crlf)
(printout t "nothing returns [" (nothing) "]" crlf)
(defrule count
   ?f <- (n ?n&:(< ?n 10))
   =>
   (retract ?f)
   (assert (n (+ ?n 1)))
   (printout t "n=" ?n crlf)
   (if (= ?n 3) then (halt) (printout t "halt does not end the RHS" crlf)))
(defrule stop-rhs
   (declare (salience 10))
   (n 6)
   =>
   (printout t "return in a rule RHS ends the RHS" crlf)
   (return)
   (printout t "never printed" crlf))
(reset)
(assert (n 0))
(run)
(printout t "-- halted, agenda:" crlf)
(agenda)
(run)
(exit)

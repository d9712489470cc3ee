; A fact-set query at the top level over a relation no construct or fact has defined: CLIPS
; refuses the command as it parses it ([PRNTUTIL1]) and goes on with the next.
(deftemplate item (slot n))
(assert (item (n 1)) (item (n 2)))
(printout t "start" crlf)
(do-for-all-facts ((?f go)) TRUE (retract ?f))
(printout t (find-all-facts ((?f nope)) TRUE) crlf)
(printout t (any-factp ((?i item) (?g gone)) TRUE) crlf)
(do-for-all-facts ((?i item)) TRUE (printout t "item " ?i:n crlf))
(assert (go))
(do-for-all-facts ((?f go)) TRUE (retract ?f) (printout t "gone" crlf))
(exit)

; refraction: a rule fires once per fact combination; modify makes a new fact, so every rule matching it reactivates
(deftemplate ctr (slot n) (slot tag))
(defrule a-sees (ctr (n ?n)) => (printout t "a-sees " ?n crlf))
(defrule b-sees (ctr (tag ?t)) => (printout t "b-sees tag " ?t crlf))
(defrule bump
   (declare (salience -10))
   ?c <- (ctr (n ?n&:(< ?n 3)))
   =>
   (printout t "bump " ?n crlf)
   (modify ?c (n (+ ?n 1))))
(defrule same-slot-value
   (declare (salience -5))
   ?c <- (ctr (n 3) (tag x))
   (not (done))
   =>
   (assert (done))
   (printout t "modify with the same value, f-" (fact-index ?c) crlf)
   (bind ?new (modify ?c (tag x)))
   (printout t "is now f-" (fact-index ?new) crlf))
(defrule change-tag
   (declare (salience -6))
   ?c <- (ctr (n 3) (tag x))
   =>
   (modify ?c (tag y)))
(reset)
(assert (ctr (n 0) (tag x)))
(run)
(printout t "-- second (run) fires nothing (refraction)" crlf)
(run)
(printout t "-- refresh re-activates a rule for existing matches" crlf)
(refresh a-sees)
(run)
(facts)
(exit)

; fact-existp, fact-relation, fact-slot-value, fact-slot-names on addresses and indices; a run-time
; error (division by zero) halts the rule's actions as CLIPS reports it
(deftemplate p (slot name) (multislot kids))
(defrule r ?f <- (p (name ?n)) (a ?x) ?g <- (a ?) =>
  (printout t (fact-existp ?f) " " (fact-relation ?f) " " (fact-slot-value ?f name) " " (fact-slot-value ?f kids) " " (fact-slot-names ?f) crlf)
  (printout t (fact-relation ?g) " " (fact-slot-value ?g implied) " " (fact-slot-names ?g) " " (fact-existp 1) " " (fact-existp 99) " " (fact-relation 99) crlf)
  (retract ?f)
  (printout t (fact-existp ?f) " " (fact-relation ?f) " " (fact-slot-value ?f name) crlf)
  (if (fact-existp 2) then (printout t "f-2 is " (fact-slot-value 2 implied) crlf)))
(defrule divide (declare (salience -1)) (a ?x) =>
  (printout t "before" crlf)
  (printout t (/ 1 (- ?x 1)) crlf)
  (printout t "not reached" crlf))
(assert (p (name bob) (kids a b)) (a 1))
(run)
(printout t "after the run" crlf)
(facts)
(exit)

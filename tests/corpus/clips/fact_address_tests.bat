; Fact variables read in a test: the fact's address (WINEX's (test (neq ?rem1 ?rem2)), fact-index
; of two patterns' facts).
(deftemplate attribute (slot name) (slot value) (slot certainty))
(defrule combine-certainties
  (declare (salience 100) (auto-focus TRUE))
  ?rem1 <- (attribute (name ?rel) (value ?val) (certainty ?per1))
  ?rem2 <- (attribute (name ?rel) (value ?val) (certainty ?per2))
  (test (neq ?rem1 ?rem2))
  =>
  (retract ?rem1)
  (modify ?rem2 (certainty (/ (- (* 100 (+ ?per1 ?per2)) (* ?per1 ?per2)) 100))))
(defrule show (attribute (name ?n) (value ?v) (certainty ?c)) => (printout t ?n " " ?v " " ?c crlf))
(defrule pair ?a <- (p ?x) ?b <- (p ?y&~?x) (test (< (fact-index ?a) (fact-index ?b))) => (printout t "pair " ?x " " ?y " " (eq ?a ?b) crlf))
(assert (attribute (name color) (value red) (certainty 40)) (attribute (name color) (value red) (certainty 50)) (attribute (name size) (value big) (certainty 70)))
(assert (p 1) (p 2) (p 3))
(run)
(exit)

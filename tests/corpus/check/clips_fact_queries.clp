;; Fact-set queries refused: an unknown template, a slot its template lacks, a malformed
;; template list, an extra argument to a query without actions, ?var:slot outside a query.
(deftemplate a (slot n))
(defrule r1 => (do-for-all-facts ((?x zz)) TRUE (printout t ?x crlf)))
(defrule r2 => (printout t (any-factp ((?x a)) (> ?x:m 1)) crlf))
(defrule r3 => (printout t (any-factp (?x a) TRUE) crlf))
(defrule r4 => (printout t (find-fact ((?x a)) TRUE extra) crlf))
(defrule r5 => (printout t ?y:n crlf))

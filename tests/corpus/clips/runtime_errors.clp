;; runtime_errors: type errors in rules' actions and in a deffunction, as CLIPS reports them
;; ([ARGACCES5], then [PRCCODE4] for each deffunction and the rule), a printout that fails
;; part way (the parts before it printed)
(deffunction half (?x) (bind ?y (/ ?x 2)) (+ ?y (str-length ?x)))
(defrule r (n ?x) => (printout t "r " ?x " " (half ?x) crlf) (printout t "after" crlf))
(defrule s (m ?x) => (printout t "s " (+ ?x 1) " " (* ?x 2) crlf))
(defrule t2 (k ?x) => (bind ?z (max ?x 3)) (printout t "t " ?z crlf))
(defrule u (j ?x) => (printout t "u " (nth$ ?x (create$ a b)) (sub-string ?x 2 "abc") crlf))
(defrule v (w ?x) => (printout t "v " (str-cat ?x) (sym-cat a ?x) (upcase ?x) crlf))
(deffunction outer (?x) (bind ?r (half ?x)) ?r)
(defrule w (deep ?x) => (printout t "deep " (outer ?x) crlf))

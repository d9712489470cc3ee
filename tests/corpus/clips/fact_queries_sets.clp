;; fact_queries_sets: several members (the first varies slowest), a member's fact retracted
;; while the inner member still moves, break, the delayed form retracting what it found
(deftemplate a (slot n))
(deftemplate b (slot n))
(deffacts init (a (n 1)) (a (n 2)) (b (n 10)) (b (n 20)) (b (n 30)))
(defrule go
  =>
  (do-for-all-facts ((?x a) (?y b)) TRUE
     (printout t ?x:n " " ?y:n crlf)
     (if (= ?y:n 10) then (retract ?x)))
  (printout t "--" crlf)
  (do-for-all-facts ((?y b)) TRUE
     (printout t ?y:n crlf)
     (if (= ?y:n 20) then (break)))
  (printout t "--" crlf)
  (delayed-do-for-all-facts ((?y b)) TRUE
     (printout t "d " ?y:n crlf)
     (retract ?y))
  (printout t "--" crlf)
  (assert (b (n 5)) (b (n 6)))
  (delayed-do-for-all-facts ((?y b) (?z b)) (< ?y:n ?z:n)
     (printout t "e " ?y:n " " ?z:n crlf)
     (retract ?z))
  (printout t (do-for-fact ((?y b)) TRUE) crlf)
  (printout t (do-for-fact ((?y b)) FALSE 1) crlf)
  (bind ?k 3)
  (printout t (find-all-facts ((?y a b)) (> ?y:n ?k)) crlf))

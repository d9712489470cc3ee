; A fact-set query whose actions change the facts it walks: a fact that goes (modified,
; retracted) leaves the query on the fact that followed it then, as CLIPS's retracted fact
; keeps its link to the next one. A modified fact is met again only through a fact the query
; had still to reach.
(deftemplate emp (slot name) (slot dept) (slot sal))
(deffacts staff
   (emp (name a) (dept y) (sal 10))
   (emp (name b) (dept x) (sal 20))
   (emp (name c) (dept y) (sal 30)))
(deftemplate counter (slot n))
(assert (counter (n 0)))
(do-for-all-facts ((?c counter)) TRUE (modify ?c (n (+ ?c:n 1))))
(facts)
(reset)
(do-for-all-facts ((?e emp)) (and (eq ?e:dept y) (< ?e:sal 15)) (modify ?e (sal (+ ?e:sal 1))))
(facts)
(reset)
(do-for-all-facts ((?e emp)) (< ?e:sal 40) (modify ?e (sal (+ ?e:sal 5))))
(facts)
(reset)
; retracting the next fact, then the current one
(do-for-all-facts ((?e emp)) TRUE
   (printout t "at " ?e:name crlf)
   (if (eq ?e:name a) then (do-for-fact ((?n emp)) (eq ?n:name b) (retract ?n)) (retract ?e)))
(facts)
(reset)
; asserting while walking: the new facts are reached
(do-for-all-facts ((?e emp)) (< ?e:sal 25)
   (assert (emp (name (sym-cat ?e:name +)) (dept ?e:dept) (sal (+ ?e:sal 10)))))
(facts)
(reset)
; two members: the inner walk starts again for each outer fact
(do-for-all-facts ((?e emp) (?f emp)) (and (neq ?e ?f) (eq ?e:dept ?f:dept))
   (printout t ?e:name " " ?f:name crlf)
   (if (eq ?f:name a) then (retract ?f)))
(facts)
(defrule raise
   ?d <- (raise ?dept)
   =>
   (retract ?d)
   (do-for-all-facts ((?e emp)) (and (eq ?e:dept ?dept) (< ?e:sal 50)) (modify ?e (sal (* ?e:sal 2)))))
(reset)
(assert (raise y))
(run)
(facts)
(reset)
(delayed-do-for-all-facts ((?e emp)) TRUE (modify ?e (sal 0)))
(facts)
(exit)

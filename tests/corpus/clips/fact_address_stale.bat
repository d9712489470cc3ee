; a fact address after its fact was modified names a retracted fact: modify asserts the changed
; copy (FALSE when equal to a live fact), retract does nothing; modify and retract of a fact
; address passed to a deffunction (the one deftemplate with the slots named)
(deftemplate item (slot name) (slot n (default 0)) (slot done (default no)))
(deffunction mark (?f) (modify ?f (done yes)))
(deffunction kill (?f) (retract ?f))
(defrule twice ?f <- (item (name a) (n 0)) => (modify ?f (n 1)) (printout t "one" crlf) (modify ?f (n 2)) (printout t "two" crlf))
(defrule gone ?f <- (item (name b) (n 0)) => (modify ?f (n 1)) (retract ?f) (printout t "retract of the old address" crlf))
(defrule r ?f <- (item (name ?n&c|d) (done no)) => (printout t (mark ?f) crlf) (printout t "marked " ?n " " (mark ?f) crlf))
(defrule k ?f <- (item (name d) (done yes)) => (kill ?f))
(assert (item (name a)) (item (name b)) (item (name c)) (item (name d)))
(run)
(facts)
(exit)

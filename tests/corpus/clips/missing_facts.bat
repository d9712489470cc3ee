; A fact index that names no fact: retract, fact-slot-value, fact-relation and fact-slot-names say
; [PRNTUTIL1] and go on (fact-existp only answers FALSE).
(assert (a) (b) (c))
(watch facts)
(retract 2 9 1 2)
(retract *)
(retract 0)
(facts)
(deftemplate p (slot x))
(assert (p (x 1)))
(printout t (fact-slot-value 9 x) " " (fact-relation 7) " " (fact-slot-names 8) " " (fact-existp 6) crlf)
(defrule r => (printout t (fact-slot-value 99 x) crlf) (printout t "after" crlf))
(run)
(exit)

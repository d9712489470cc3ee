; watch facts, rules and activations: the ==> / <== / FIRE trace lines, during reset, run, assert and retract
(deftemplate box (slot id) (multislot contents))
(defrule open
   ?b <- (box (id ?i) (contents $?c&:(> (length$ ?c) 0)))
   (open ?i)
   =>
   (modify ?b (contents))
   (printout t "emptied box " ?i " of " ?c crlf))
(defrule none-open
   (declare (salience -1))
   (not (open ?))
   =>
   (printout t "no box is open" crlf))
(deffacts boxes (box (id 1) (contents a b)) (box (id 2)))
(watch facts)
(watch rules)
(watch activations)
(reset)
(run)
(assert (open 1))
(assert (open 2))
(run)
(printout t "-- close both boxes" crlf)
(retract 3 4)
(printout t "-- a new full, open box" crlf)
(assert (box (id 3) (contents z)) (open 3))
(agenda)
(run)
(exit)

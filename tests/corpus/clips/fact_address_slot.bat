; A slot holding a fact's address, matched against a fact variable of an earlier pattern
; (CLIPS's cam.clp: (moves (id ?node)) after ?node <- (status ...)).
(deftemplate status (slot parent) (slot move))
(deftemplate moves (slot id) (multislot list))
(defrule start
   =>
   (bind ?s1 (assert (status (parent no-parent) (move first))))
   (bind ?s2 (assert (status (parent ?s1) (move second))))
   (assert (moves (id ?s2) (list done))))
(defrule walk-back
   ?node <- (status (parent ?parent) (move ?move))
   ?mv <- (moves (id ?node) (list $?rest))
   =>
   (modify ?mv (id ?parent) (list ?move ?rest)))
(defrule print
   ?mv <- (moves (id no-parent) (list $?m))
   =>
   (retract ?mv)
   (printout t "moves: " ?m crlf))
(defrule not-this-one
   ?node <- (status (move second))
   (not (moves (id ?node)))
   =>
   (printout t "second has no moves now" crlf))
(reset)
(run)
(exit)

; single-field wildcard ? in ordered facts and template slots
(deftemplate rec (slot a) (slot b) (slot c))
(deffacts d
   (triple 1 2 3) (triple x y z) (triple 1 2) (triple 1 2 3 4)
   (rec (a 1) (b 2) (c 3)) (rec (a 1) (b 9) (c 3)))
(defrule three (triple ? ? ?) => (printout t "a triple of three fields" crlf))
(defrule first-one (triple 1 ? ?) => (printout t "three fields starting with 1" crlf))
(defrule middle (triple ?x ? ?z) => (printout t "ends " ?x " " ?z crlf))
(defrule two (triple ? ?) => (printout t "exactly two fields" crlf))
(defrule rec-c3 (rec (a ?) (c 3)) => (printout t "rec with c 3" crlf))
(reset)
(run)
(exit)

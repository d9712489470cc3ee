; An error in a deffunction's actions halts it by name ([PRCCODE4] ... deffunction f.), then
; the rule or command that called it; at the top level also a deffunction that is one
; expression (which prodc inlines into a rule's actions: there the line is missing).
(deffunction safe (?a ?b) (/ ?a ?b))
(deffunction steps (?a ?b) (bind ?x 1) (/ ?a ?b))
(deffunction sq (?x) (* ?x ?x))
(deffunction ratio (?x) (/ (sq ?x) (- ?x 3)))
(printout t "1: " (safe 1 0) crlf)
(printout t "2: " (steps 1 0) crlf)
(bind ?z (safe 3 0))
(safe 3 0)
(printout t "3: " (ratio 2) " " (ratio 6) crlf)
(printout t "4: " (ratio 3) crlf)
(defrule r (n ?x&:(> (sq ?x) 3)) => (printout t "r " ?x " " (steps 6 (- ?x 3)) crlf))
(assert (n 1) (n 4) (n 3))
(run)
(printout t "done" crlf)
(exit)

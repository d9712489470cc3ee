; variable constraints: a variable repeated inside a pattern and across patterns (joins)
(deftemplate edge (slot from) (slot to))
(deffacts graph
   (edge (from a) (to b)) (edge (from b) (to c)) (edge (from c) (to a))
   (edge (from b) (to d)) (edge (from d) (to d))
   (pair 1 1) (pair 1 2) (pair 2 2))
(defrule path2
   (edge (from ?x) (to ?y))
   (edge (from ?y) (to ?z))
   =>
   (printout t "path " ?x " -> " ?y " -> " ?z crlf))
(defrule self-loop
   (edge (from ?x) (to ?x))
   =>
   (printout t "self loop at " ?x crlf))
(defrule same-pair
   (pair ?a ?a)
   =>
   (printout t "pair of equal " ?a crlf))
(defrule triangle
   (edge (from ?x) (to ?y))
   (edge (from ?y) (to ?z))
   (edge (from ?z) (to ?x))
   (test (neq ?x ?y))
   =>
   (printout t "triangle " ?x ?y ?z crlf))
(reset)
(run)
(exit)

; test_placement: `test` CEs after several joins whose first conjuncts could be tried earlier:
; same activations, globals read when the test is reached
(defglobal ?*limit* = 10)
(defrule triangle
   (e ?x ?y&~?x)
   (e ?y ?z&~?x&~?y)
   (e ?z ?x)
   (test (and (< ?x ?y) (< ?x ?z)))
   =>
   (printout t "triangle " ?x " " ?y " " ?z crlf))
(defrule typed
   (v ?a ?x)
   (w ?a ?y)
   (w ?y ?z)
   (test (and (> ?x 0) (< ?y ?z)))
   =>
   (printout t "typed " ?a " " ?x " " ?y " " ?z crlf))
(defrule late-error
   (v ?a ?x)
   (w ?a ?y)
   (w ?y ?z)
   (test (and (eq ?a k) (> ?z 1)))
   =>
   (printout t "late " ?a " " ?z crlf))
(defrule global-test
   (v ?a ?x)
   (w ?a ?y)
   (w ?y ?z)
   (test (< ?x ?*limit*))
   =>
   (printout t "under limit " ?a " " ?x crlf))
(defrule between-not
   (v ?a ?x)
   (not (w ?a ?a))
   (w ?a ?y)
   (test (> ?x 1))
   =>
   (printout t "between-not " ?a " " ?x " " ?y crlf))
(watch activations)
(reset)
(assert (e 1 2) (e 2 3) (e 3 1) (e 2 1) (e 1 3) (e 3 2) (e 4 1) (e 1 4) (e 4 2))
(run)
(assert (v a 5) (v b -1) (v k 2))
(assert (w a 1) (w b 1) (w c 1) (w k 1) (w 1 2) (w 1 0))
(run)
(assert (v e 60) (w e 3))
(run)
(bind ?*limit* 100)
(assert (v d 50) (w d 1) (w 3 4))
(run)
(exit)

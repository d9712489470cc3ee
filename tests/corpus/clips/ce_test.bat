; test CE: arbitrary expression over bound variables, including at the start of the LHS
(defrule ordered-pair
   (num ?x)
   (num ?y)
   (test (< ?x ?y))
   (test (= (mod (+ ?x ?y) 2) 0))
   =>
   (printout t ?x " < " ?y " with even sum" crlf))
(defrule first-test
   (test (> 3 2))
   (num ?x&:(> ?x 3))
   =>
   (printout t "test first, then num " ?x crlf))
(defrule test-fn
   (word ?w)
   (test (eq (sub-string 1 1 ?w) "b"))
   =>
   (printout t ?w " starts with b" crlf))
(reset)
(assert (num 1) (num 2) (num 3) (num 4) (num 5))
(assert (word "bat") (word "cat") (word "ball"))
(run)
(exit)

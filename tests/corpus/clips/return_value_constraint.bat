; = return-value constraints: a slot must equal the value of an expression
(deftemplate sq (slot n) (slot sq))
(deffacts d
   (n 2) (n 3) (n 4)
   (sq (n 2) (sq 4)) (sq (n 3) (sq 10)) (sq (n 4) (sq 16))
   (val 6) (val 7))
(defrule good-square
   (n ?x)
   (sq (n ?x) (sq =(* ?x ?x)))
   =>
   (printout t ?x " squared is right" crlf))
(defrule bad-square
   (n ?x)
   (sq (n ?x) (sq ?s&~=(* ?x ?x)))
   =>
   (printout t ?x " squared is not " ?s crlf))
(defrule double
   (n ?x)
   (val =(+ ?x ?x))
   =>
   (printout t "val " (+ ?x ?x) " is twice " ?x crlf))
(defrule next
   (n ?x)
   (n =(+ ?x 1)|=(+ ?x 2))
   =>
   (printout t ?x " has a successor within 2" crlf))
(reset)
(run)
(exit)

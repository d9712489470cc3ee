; : predicate constraints, alone and combined with & | ~ and with variables bound earlier
(deffacts d (num 1) (num 5) (num 10) (num -3) (num 2.5) (num abc) (limit 4))
(defrule big (num ?x&:(numberp ?x)&:(> ?x 4)) => (printout t "big " ?x crlf))
(defrule nonnum (num ?x&:(not (numberp ?x))) => (printout t "not a number " ?x crlf))
(defrule neg-or-float (num ?x&:(floatp ?x)|:(and (integerp ?x) (< ?x 0))) => (printout t "float or negative " ?x crlf))
(defrule under-limit
   (limit ?l)
   (num ?x&:(numberp ?x)&:(< ?x ?l))
   =>
   (printout t ?x " under limit " ?l crlf))
(defglobal ?*min* = 9)
(defrule global-pred (num ?x&:(integerp ?x)&:(> ?x ?*min*)) => (printout t "above global " ?x crlf))
(defrule bare (limit ?l) (num :(= ?l 4)) => (printout t "bare predicate, limit is 4" crlf))
(reset)
(run)
(exit)

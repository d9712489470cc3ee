; defrule: LHS patterns bind variables, RHS actions; a rule fires once per matching combination
(deftemplate emp (slot name) (slot dept))
(deftemplate dept (slot id) (slot title))
(deffacts data
   (dept (id 1) (title sales))
   (dept (id 2) (title research))
   (emp (name ann) (dept 1))
   (emp (name bob) (dept 2))
   (emp (name cid) (dept 1))
   (emp (name dan) (dept 3)))
(defrule works-in
   "an employee and the title of her department"
   (emp (name ?n) (dept ?d))
   (dept (id ?d) (title ?t))
   =>
   (printout t ?n " works in " ?t crlf))
(defrule no-pattern
   =>
   (printout t "rule with no LHS fires once after reset" crlf))
(reset)
(run)
(printout t "again:" crlf)
(run)
(reset)
(run)
(exit)

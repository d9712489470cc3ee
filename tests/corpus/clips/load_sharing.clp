; loaded by load_sharing.bat: rules that share their first patterns show =j (shared join) in the Defining lines
(deftemplate order (slot id) (slot cust) (slot total))
(deftemplate cust (slot id) (slot tier))
(deffacts orders
   (order (id 1) (cust c1) (total 50))
   (order (id 2) (cust c2) (total 500))
   (cust (id c1) (tier gold))
   (cust (id c2) (tier basic)))
(defrule gold-order
   (order (id ?o) (cust ?c))
   (cust (id ?c) (tier gold))
   =>
   (printout t "order " ?o " is gold" crlf))
(defrule big-order
   (order (id ?o) (cust ?c))
   (cust (id ?c) (tier gold))
   (order (id ?o) (total ?t&:(> ?t 10)))
   =>
   (printout t "order " ?o " gold and over 10" crlf))
(defrule any-big
   (order (id ?o) (total ?t&:(> ?t 100)))
   =>
   (printout t "order " ?o " over 100" crlf))
(defrule no-orders (not (order)) => (printout t "no orders" crlf))
(defrule same-as-gold
   (order (id ?o) (cust ?c))
   (cust (id ?c) (tier gold))
   =>
   (printout t "order " ?o " is gold (again)" crlf))
(defrule count-orders (order (id ?o)) => (printout t "saw order " ?o crlf))
(defrule test-first (test (> 2 1)) (order (id ?o)) => (printout t "test first " ?o crlf))
(defrule two-nots (not (x)) (not (y)) (order (id 1)) => (printout t "no x, no y" crlf))

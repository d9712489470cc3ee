;; Orders priced item by item; under lex and mea, activations of one fact go by the rules'
;; complexity (the more complex first), then the one made first. Run under each strategy.
(deftemplate order (slot id) (slot status (default new)) (multislot items) (slot total (default 0)))
(deftemplate price (slot item) (slot cost))
(deffacts data
  (price (item apple) (cost 3)) (price (item pear) (cost 4)) (price (item fig) (cost 7))
  (order (id 1) (items apple pear)) (order (id 2) (items fig)) (order (id 3) (items))
  (order (id 4) (items apple apple fig)))
(defrule empty-order
  ?o <- (order (id ?i) (status new) (items))
  =>
  (modify ?o (status empty))
  (printout t "order " ?i " is empty" crlf))
(defrule price-item
  ?o <- (order (id ?i) (status new) (items ?first $?rest) (total ?t))
  (price (item ?first) (cost ?c))
  =>
  (modify ?o (items ?rest) (total (+ ?t ?c)))
  (printout t "order " ?i ": " ?first " costs " ?c crlf))
(defrule any-new
  (order (id ?i) (status new))
  =>
  (printout t "order " ?i " is new" crlf))
(defrule done
  ?o <- (order (id ?i) (status new) (items) (total ?t&:(> ?t 0)))
  =>
  (modify ?o (status done))
  (printout t "order " ?i " total " ?t crlf))
(defrule big
  (order (id ?i) (status done) (total ?t&:(> ?t 8)))
  =>
  (printout t "order " ?i " is big" crlf))

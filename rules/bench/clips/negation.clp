;; Negation-heavy benchmark: rules whose `not` CEs are re-evaluated as a large working memory changes.
;; 1. Selection sort: repeatedly remove the smallest (item ?v) (there is no item with a smaller key),
;;    N items with keys scrambled by an LCG, so each retraction re-opens the `not` of the others.
;; 2. Orders without a shipment: each shipped item retracts its open-order activation; orders
;;    that are never shipped are counted at the end (not over a growing set of shipments).
(defglobal ?*n* = 2200 ?*sorted* = 0 ?*last* = -1 ?*unordered* = 0 ?*open* = 0)

(deffunction key (?i) (mod (+ (* ?i 7919) 13) 10007))

(defrule make-items
   ?g <- (make ?i)
   =>
   (retract ?g)
   (assert (item (key ?i) ?i))
   (assert (order ?i))
   (if (< (+ ?i 1) ?*n*) then (assert (make (+ ?i 1)))))

(defrule smallest
   (declare (salience -1))
   (not (make ?))
   ?f <- (item ?k ?i)
   (not (item ?k2&:(< ?k2 ?k) ?))
   =>
   (retract ?f)
   (if (< ?k ?*last*) then (bind ?*unordered* (+ ?*unordered* 1)))
   (bind ?*last* ?k)
   (bind ?*sorted* (+ ?*sorted* 1))
   (if (<> (mod ?i 3) 0) then (assert (shipment ?i))))

(defrule open-order
   (declare (salience -2))
   (not (item ? ?))
   (order ?i)
   (not (shipment ?i))
   =>
   (bind ?*open* (+ ?*open* 1)))

(defrule report
   (declare (salience -10))
   (not (make ?))
   (not (item ? ?))
   =>
   (printout t "sorted " ?*sorted* " items, " ?*unordered* " out of order, last key " ?*last*
      ", open orders " ?*open* crlf))

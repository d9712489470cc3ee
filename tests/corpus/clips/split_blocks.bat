; A pattern that matches a multislot in several ways ($? ?n $?) has CLIPS's pattern nodes of the
; slot's fields where it names the slot. Patterns of the same cut share them: the fact takes each
; way of matching (each split) through all their alpha nodes before the next split, so the rules
; of one cut take turns. A cut of another shape, or one named after another slot's test, is a
; subtree of its own.
(deftemplate o (slot id) (multislot items) (slot status))
(defrule A (o (items $?b ?n $?a) (status open)) => (printout t "A " ?n " after " (length$ ?b) crlf))
(defrule B (o (items $? ?n $?) (status open)) => (printout t "B " ?n crlf))
(defrule C (o (items $? ?n $?) (id 1)) => (printout t "C " ?n crlf))
(defrule D (o (items $? ?n $?)) => (printout t "D " ?n crlf))
(assert (o (id 1) (items x y z) (status open)))
(agenda)
(run)
(clear)
(deftemplate o (slot id) (multislot items) (slot status))
(defrule A (o (items $?b ?n $?a) (status open)) => (printout t "A " ?n crlf))
(defrule B (o (items ?n $?)) => (printout t "B " ?n crlf))
(defrule C (o (items $? ?n)) => (printout t "C " ?n crlf))
(defrule D (o (items $? ?n $?)) => (printout t "D " ?n crlf))
(defrule E (o (status open) (items $? ?n $?)) => (printout t "E " ?n crlf))
(assert (o (id 1) (items x y z) (status open)))
(run)
(set-strategy breadth)
(assert (o (id 2) (items p q) (status open)))
(run)
(set-strategy depth)
(clear)
; Two orders of one stock: which rule's line is printed first follows the shared cut.
(deftemplate item (slot name) (slot qty (default 1)))
(deftemplate order (slot id) (multislot items) (slot status (default open)))
(deffacts stock
  (item (name apple) (qty 10)) (item (name bread) (qty 0)) (item (name milk))
  (order (id 1) (items apple milk)) (order (id 2) (items bread milk apple)))
(defrule in-stock
  (order (id ?id) (items $?before ?name $?after) (status open))
  (item (name ?name) (qty ?q&:(> ?q 0)))
  =>
  (printout t "order " ?id ": " ?name " (" (length$ ?before) " before, " (length$ ?after) " after)" crlf))
(defrule out-of-stock
  (order (id ?id) (items $? ?name $?))
  (item (name ?name) (qty 0))
  =>
  (printout t "order " ?id ": " ?name " is out of stock" crlf))
(reset)
(agenda)
(run)
(exit)

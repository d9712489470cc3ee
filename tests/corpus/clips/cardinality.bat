; A multislot's (cardinality least most): an assert that gives it literal values of a count
; outside them is refused when CLIPS reads it; values a variable gives are not counted.
(deftemplate s (multislot h (cardinality 1 3)) (multislot any (cardinality 2 ?VARIABLE)))
(assert (s (h 1 2 3 4)))
(assert (s (h)))
(assert (s (h 1) (any x)))
(assert (s (h 1 2) (any x y z w)))
(bind ?*v* (create$ 1 2 3 4 5))
(defglobal ?*v* = (create$ 1 2 3 4 5))
(assert (s (h ?*v*) (any a b)))
(facts)
(exit)

; watch statistics: after each (run) CLIPS prints "N rules fired" and mean/maximum numbers of facts, instances, activations
(defrule grow
   ?f <- (n ?n&:(< ?n 20))
   =>
   (assert (n (+ ?n 1)) (m ?n))
   (retract ?f))
(defrule shrink
   (declare (salience -1))
   ?f <- (m ?)
   =>
   (retract ?f))
(watch statistics)
(reset)
(assert (n 0))
(run)
(printout t "-- a run with no rule to fire:" crlf)
(run)
(printout t "-- with many facts left in working memory:" crlf)
(loop-for-count (?i 1 50) (assert (k ?i)))
(defrule pairs (k ?a) (k ?b&:(= ?b (* 2 ?a))) => (assert (pair ?a ?b)))
(run)
(exit)

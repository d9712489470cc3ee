; auto-focus rule property: a rule in another module fires as soon as it is activated
(defmodule MAIN (export ?ALL))
(deftemplate reading (slot sensor) (slot value))
(defmodule ALARM (import MAIN ?ALL))
(defrule ALARM::too-high
   (declare (auto-focus TRUE))
   (reading (sensor ?s) (value ?v&:(> ?v 100)))
   =>
   (printout t "ALARM: sensor " ?s " reads " ?v " stack " (get-focus-stack) crlf))
(defrule ALARM::not-autofocus
   (reading (sensor ?s))
   =>
   (printout t "plain ALARM rule for " ?s crlf))
(defrule MAIN::produce
   ?f <- (step ?n&:(< ?n 4))
   =>
   (retract ?f)
   (printout t "MAIN step " ?n crlf)
   (assert (reading (sensor (sym-cat s ?n)) (value (* ?n 40))))
   (assert (step (+ ?n 1))))
(deffacts MAIN::start (step 1))
(reset)
(run)
(printout t "focus stack at end " (get-focus-stack) crlf)
(exit)

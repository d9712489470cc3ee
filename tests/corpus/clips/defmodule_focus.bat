; defmodule with export/import; focus stack: focus several modules, pop-focus, get-focus-stack
(defmodule MAIN (export deftemplate task))
(deftemplate MAIN::task (slot id) (slot phase))
(defmodule A (import MAIN deftemplate task) (export deftemplate note))
(deftemplate A::note (slot text))
(defmodule B (import MAIN deftemplate task) (import A deftemplate note))
(defrule MAIN::start
   =>
   (printout t "MAIN start, focusing B then A" crlf)
   (focus B A)
   (printout t "stack " (get-focus-stack) crlf))
(defrule A::a-task
   (task (id ?i) (phase a))
   =>
   (printout t "A sees task " ?i " stack " (get-focus-stack) crlf)
   (assert (note (text (str-cat "from A " ?i)))))
(defrule A::a-quit
   (declare (salience -10))
   =>
   (printout t "A done" crlf))
(defrule B::b-note
   (note (text ?t))
   =>
   (printout t "B sees note: " ?t crlf))
(defrule B::b-task
   (task (id ?i) (phase b))
   =>
   (printout t "B sees task " ?i ", pop-focus" crlf)
   (pop-focus)
   (printout t "after pop-focus, still in RHS" crlf))
(defrule B::b-never
   (declare (salience -5))
   (task (id ?i) (phase b))
   =>
   (printout t "B low-salience task " ?i crlf))
(deffacts MAIN::tasks (task (id 1) (phase a)) (task (id 2) (phase b)) (task (id 3) (phase a)))
(reset)
(printout t "current module " (get-current-module) crlf)
(run)
(printout t "after run stack " (get-focus-stack) crlf)
(printout t "--- second run focuses B only" crlf)
(focus B)
(run)
(exit)

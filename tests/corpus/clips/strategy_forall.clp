; strategy_forall.clp: tasks scheduled when every task they come after has started (a forall over a
; multifield), in modules; run under several strategies by strategy_forall.bat
(defmodule MAIN (export ?ALL))
(deftemplate task (slot name) (slot dur (type INTEGER)) (multislot after) (slot start (default -1)))
(deftemplate phase (slot name))
(deffunction fib (?n) (if (< ?n 2) then ?n else (+ (fib (- ?n 1)) (fib (- ?n 2)))))
(deffunction classify (?d)
   (switch ?d
      (case 1 then short)
      (case 2 then short)
      (case 5 then long)
      (default medium)))
(deffacts tasks
   (task (name design) (dur 3))
   (task (name build) (dur 5) (after design))
   (task (name test) (dur 2) (after build))
   (task (name docs) (dur 1) (after design))
   (task (name ship) (dur 1) (after test docs)))
(defrule MAIN::start
   =>
   (printout t "fib(15) = " (fib 15) crlf)
   (bind ?i 0)
   (while (< ?i 3) do (bind ?i (+ ?i 1)) (printout t "tick " ?i crlf))
   (loop-for-count (?j 2 4) (printout t "j=" ?j " "))
   (printout t crlf)
   (focus PLAN REPORT))

(defmodule PLAN (import MAIN ?ALL))
(defrule PLAN::schedule-root
   ?t <- (task (name ?n) (after) (start -1))
   =>
   (modify ?t (start 0)))
(defrule PLAN::schedule-next
   ?t <- (task (name ?n) (after $?deps) (start -1))
   (forall (task (name ?d&:(member$ ?d ?deps))) (task (name ?d) (start ?s&~-1)))
   =>
   (bind ?latest 0)
   (foreach ?d ?deps
      (bind ?latest (+ ?latest 1)))
   (modify ?t (start 1)))
(defmodule REPORT (import MAIN ?ALL))
(defrule REPORT::show
   (task (name ?n) (dur ?d) (start ?s))
   =>
   (printout t ?n " starts at " ?s ", " (classify ?d) crlf))
(defrule REPORT::done
   (declare (salience -5))
   =>
   (printout t "focus stack: " (get-focus-stack) crlf)
   (return))

; focus_modules.clp: items checked in one module and processed in another, an auto-focus alarm
(defmodule MAIN (export deftemplate item))
(deftemplate item (slot id) (slot stage (default new)))
(deffacts items (item (id 1)) (item (id 2)) (item (id 3)))
(defrule MAIN::kick => (focus CHECK PROCESS))
(defmodule CHECK (import MAIN deftemplate item))
(defrule CHECK::validate
   ?i <- (item (id ?n&:(oddp ?n)) (stage new))
   =>
   (modify ?i (stage valid)))
(defrule CHECK::reject
   ?i <- (item (id ?n&:(evenp ?n)) (stage new))
   =>
   (modify ?i (stage rejected))
   (printout t "rejected " ?n crlf))
(defmodule PROCESS (import MAIN deftemplate item))
(defrule PROCESS::work
   ?i <- (item (id ?n) (stage valid))
   =>
   (printout t "working " ?n crlf)
   (modify ?i (stage done)))
(defrule PROCESS::alarm
   (declare (auto-focus TRUE))
   (item (stage rejected))
   =>
   (printout t "alarm in " (get-focus) crlf)
   (pop-focus))

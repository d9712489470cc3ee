; not CE: fires when no match; activations appear and disappear as facts come and go
(deftemplate task (slot id) (slot owner))
(defrule unowned
   (task (id ?i) (owner nil))
   (not (claim ?i))
   =>
   (printout t "task " ?i " unclaimed" crlf))
(defrule no-tasks
   (not (task))
   =>
   (printout t "there are no tasks" crlf))
(defrule no-red-no-blue
   (not (color red))
   (not (color blue))
   =>
   (printout t "neither red nor blue" crlf))
(defrule nested-var
   (task (id ?i))
   (not (task (id ?j&:(> ?j ?i))))
   =>
   (printout t "highest task id " ?i crlf))
(reset)
(run)
(assert (color green))
(assert (task (id 1)) (task (id 2)) (task (id 3)))
(assert (claim 2))
(agenda)
(run)
(assert (color red))
(assert (task (id 4)))
(retract 6)
(agenda)
(run)
(exit)

; forall CE: every student who took the exam passed it; fires again when it becomes true again
(defrule all-passed
   (forall (student ?s) (took ?s) (passed ?s))
   =>
   (printout t "every student took and passed" crlf))
(defrule class-ok
   (class ?c)
   (forall (member ?c ?s) (grade ?s ?g&:(>= ?g 50)))
   =>
   (printout t "everyone in class " ?c " has a grade >= 50" crlf))
(reset)
(printout t "-- no students at all (vacuously true):" crlf)
(run)
(assert (student ann) (student bob))
(assert (took ann) (took bob) (passed ann))
(printout t "-- bob has not passed:" crlf)
(run)
(assert (passed bob))
(printout t "-- bob passed:" crlf)
(run)
(assert (class x) (class y) (member x ann) (member x bob) (member y cid))
(assert (grade ann 70) (grade bob 40) (grade cid 90))
(printout t "-- classes:" crlf)
(run)
(exit)

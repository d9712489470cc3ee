; exists CE: fires once however many facts match, and again after all matches go and one returns
(defrule any-alarm
   (exists (alarm ?))
   =>
   (printout t "at least one alarm" crlf))
(defrule alarm-in-zone
   (zone ?z)
   (exists (alarm ?z))
   =>
   (printout t "zone " ?z " has an alarm" crlf))
(defrule each-alarm
   (alarm ?a)
   =>
   (printout t "alarm " ?a crlf))
(reset)
(assert (zone 1) (zone 2))
(assert (alarm 1) (alarm 1 extra) (alarm 2) (alarm 3))
(agenda)
(run)
(printout t "-- retract all alarms, assert one" crlf)
(retract 3 5 6)
(run)
(assert (alarm 1))
(agenda)
(run)
(exit)

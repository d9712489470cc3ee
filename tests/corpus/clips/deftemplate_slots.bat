; deftemplate: single slots, multislots, default values, slot order in (facts)
(deftemplate person
   (slot name)
   (slot age (default 30))
   (multislot kids)
   (multislot tags (default red green))
   (slot note (default "none")))
(deffacts people
   (person (name alice))
   (person (age 42) (name bob) (kids carl dora))
   (person (name eve) (tags) (note "hi there")))
(defrule show
   (person (name ?n) (age ?a) (kids $?k) (tags $?t) (note ?s))
   =>
   (printout t ?n " age " ?a " kids " ?k " tags " ?t " note " ?s " #kids " (length$ ?k) crlf))
(reset)
(facts)
(run)
(assert (person))
(facts)
(exit)

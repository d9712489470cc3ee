; logical CE (truth maintenance): facts asserted under logical support are retracted with their support
(watch facts)
(defrule infer-wet
   (logical (raining))
   =>
   (assert (ground wet)))
(defrule infer-slippery
   (logical (ground wet) (temp cold))
   =>
   (assert (ground slippery)))
(defrule umbrella
   (logical (person ?p) (raining))
   (not (indoors ?p))
   =>
   (assert (umbrella ?p)))
(reset)
(assert (raining) (temp cold) (person ann) (person bob))
(run)
(facts)
(printout t "-- ann goes indoors (her umbrella remains: not is outside logical)" crlf)
(assert (indoors ann))
(run)
(printout t "-- it gets warm" crlf)
(retract 2)
(facts)
(printout t "-- the rain stops" crlf)
(retract 1)
(facts)
(printout t "-- a supported fact asserted again by hand loses nothing when support goes" crlf)
(assert (raining))
(run)
(assert (ground wet))
(retract 10)
(facts)
(exit)

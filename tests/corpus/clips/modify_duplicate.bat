; modify and duplicate of template facts: modify replaces a fact (new index), duplicate copies
(deftemplate car (slot make) (slot color) (multislot extras) (slot miles (default 0)))
(defrule repaint
   ?c <- (car (make ?m) (color red))
   =>
   (printout t "repainting the " ?m crlf)
   (modify ?c (color blue) (extras sunroof)))
(defrule clone
   ?c <- (car (make ?m) (color blue) (miles 0))
   (not (car (make ?m) (miles 100)))
   =>
   (printout t "cloning the " ?m crlf)
   (duplicate ?c (miles 100)))
(defrule noop-modify
   ?c <- (car (make vw) (extras $?e&:(= (length$ ?e) 0)))
   =>
   (modify ?c (extras a b c)))
(reset)
(watch facts)
(assert (car (make ford) (color red)))
(assert (car (make vw) (color green)))
(run)
(unwatch facts)
(facts)
(exit)

; Which fact blocks a `not` record: CLIPS keeps an alpha memory's facts in the order they came,
; and a record's blocker is the first fact that matches, in the whole memory or in its key's
; bucket; when the blocker goes, the search goes on from there. The blocker decides when the
; record is unblocked, so the order in which ties (x5 and x8 below, both 2) print.
(deftemplate w (slot n) (slot p))
(defrule pr ?f <- (w (n ?n) (p ?p)) (not (w (p ?q&:(> ?q ?p)))) => (retract ?f) (printout t ?n " " ?p crlf))
(assert (w (n x1) (p 3)) (w (n x2) (p 5)))
(run 2)
(assert (w (n x3) (p 1)) (w (n x4) (p 4)))
(assert (w (n x5) (p 2)) (w (n x6) (p 5)) (w (n x7) (p 3)))
(assert (w (n x8) (p 2)))
(assert (w (n x9) (p 6)))
(assert (w (n x10) (p 3)))
(run)
; The same within a key's bucket: the `not` joins on the group.
(deftemplate v (slot g) (slot n) (slot p))
(defrule by-group ?f <- (v (g ?g) (n ?n) (p ?p)) (not (v (g ?g) (p ?q&:(> ?q ?p))))
   => (retract ?f) (printout t ?g " " ?n " " ?p crlf))
(assert (v (g a) (n y1) (p 3)) (v (g b) (n z1) (p 2)) (v (g a) (n y2) (p 5)))
(run 2)
(assert (v (g a) (n y3) (p 1)) (v (g a) (n y4) (p 4)) (v (g b) (n z2) (p 2)))
(assert (v (g a) (n y5) (p 2)) (v (g a) (n y6) (p 5)) (v (g b) (n z3) (p 3)) (v (g a) (n y7) (p 3)))
(assert (v (g a) (n y8) (p 2)) (v (g b) (n z4) (p 1)))
(assert (v (g a) (n y9) (p 6)))
(assert (v (g a) (n y10) (p 3)))
(run)
(exit)

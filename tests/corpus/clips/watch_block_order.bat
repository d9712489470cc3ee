; `watch activations` when a fact blocks a `not` above joins: the activations below it go in
; the order CLIPS deletes their partial matches, each join's newest first, the joins in the
; order a change makes them in (a newer rule's first); and when it goes, the activations it lets
; be are logged in the order CLIPS makes them, the unblocked records last blocked first.
(deftemplate w (slot g) (slot n) (slot p))
(defrule pairs (not (stop ?g)) (w (g ?g) (n ?a) (p ?p)) (w (g ?g) (n ?b) (p ?q&:(< ?p ?q)))
   => (printout t "pair " ?g " " ?a " " ?b crlf))
(defrule low (declare (salience 5)) (not (hold)) ?f <- (w (g ?g) (n ?n) (p ?p))
   (not (w (g ?g) (p ?q&:(< ?q ?p)))) => (retract ?f) (printout t "low " ?g " " ?n crlf))
(defrule tst (declare (salience -5)) (not (hold)) (w (n ?n) (p ?p)) (test (> ?p 2)) (not (stop ?n))
   => (printout t "tst " ?n crlf))
(watch activations)
(assert (w (g b) (n x1) (p 4)) (w (g a) (n x2) (p 3)) (w (g a) (n x3) (p 1)) (w (g b) (n x4) (p 7)))
(assert (hold))
(assert (stop a) (stop b))
(agenda)
(retract 5)
(run 3)
(exit)

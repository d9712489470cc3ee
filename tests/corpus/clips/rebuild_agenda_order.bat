; A fact of a relation no construct named yet, asserted at the top level while activations wait: the
; shell builds the session again (clips_run.rs, ensure_built); the waiting activations keep the
; order their changes gave them (here the retract of (hold) by flip: CLIPS fires every low before
; tst x2), not the order the carried facts would make them in.
(deftemplate w (slot g) (slot n) (slot p))
(defglobal ?*d* = nil)
(defrule pairs (declare (salience 0)) (not (stop ?g)) (w (g ?g) (n ?a) (p ?p)) (w (g ?g) (n ?b) (p ?q&:(< ?p ?q))) => (printout t "pair " ?g " " ?a " " ?b crlf))
(defrule low (declare (salience 0)) (not (hold)) ?f <- (w (g ?g) (n ?n) (p ?p)) (not (w (g ?g) (p ?q&:(< ?q ?p)))) => (retract ?f) (printout t "low " ?g " " ?n crlf))
(defrule tst (declare (salience 0)) (not (hold)) (w (n ?n) (p ?p)) (test (> ?p 2)) (not (stop ?n)) => (printout t "tst " ?n crlf))
(defrule flip (declare (salience -5)) ?h <- (hold) (w (p 6)) => (retract ?h) (printout t "unhold" crlf))
(assert (w (g b) (n x1) (p 1)) (w (g b) (n x2) (p 3)) (w (g a) (n x3) (p 6)))
(assert (w (g b) (n x4) (p 2)))
(bind ?*d* (assert (hold)))
(run 4)
(bind ?*d* (assert (go a)))
(run 300)
(exit)

;;; The engine's `decision` benchmark (engine/tests/support/decision.rs) in CLIPS 6.30: the same
;;; three rules over a phase and a sensor; one cycle modifies the sensor (dist = i mod 20) and
;;; fires at most one rule. `(cycles N)` runs N cycles and prints the seconds they took.
;;; Run by rules/bench/decision-vs-clips.sh.

(deftemplate sensor (slot dist (type INTEGER)))
(deftemplate phase (slot p (type SYMBOL)))

;;; The engine hands `move_to` to its host, which drops it: a function that does nothing.
(deffunction move_to (?d) TRUE)

(deffacts start
  (phase (p approach))
  (sensor (dist 100)))

(defrule approach
  (phase (p approach))
  (sensor (dist ?d&:(> ?d 5)))
  =>
  (move_to ?d))

(defrule grasp
  ?f <- (phase (p approach))
  (sensor (dist ?d&:(<= ?d 5)))
  =>
  (modify ?f (p grasp)))

(defrule lift
  ?f <- (phase (p grasp))
  =>
  (modify ?f (p approach)))

(deffunction cycles (?n)
  (bind ?s (nth$ 1 (find-fact ((?x sensor)) TRUE)))
  (bind ?t0 (time))
  (loop-for-count (?i 1 ?n)
    (bind ?s (modify ?s (dist (mod ?i 20))))
    (run 1))
  (bind ?t1 (time))
  (printout t ?n " cycles: " (- ?t1 ?t0) " s" crlf))

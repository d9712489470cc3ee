; CLIPS draws a number from random's generator for every activation it makes (for its random
; strategy), so the numbers a program gets depend on them: activations of rules defined after
; the initial fact, those a reset makes (and the ones it makes while old facts go), and those a
; modify makes. An argument with an effect of an inlined deffunction is evaluated once.
(seed 7)
(defrule r => (printout t (random 1 100) crlf) (printout t (random 1 100) crlf) (printout t (random 1 100) crlf) (printout t (random 1 100) crlf))
(reset)
(run)
(seed 7)
(defrule r2 => (bind ?a (random 1 100)) (bind ?b (random 1 100)) (bind ?c (random 1 100)) (printout t ?a " " ?b " " ?c crlf))
(reset)
(run)
(clear)
(deffunction sq (?x) (* ?x ?x))
(deffunction twice (?x) (create$ ?x ?x))
(seed 7)
(printout t (sq (random 1 100)) crlf)
(printout t (twice (gensym*)) crlf)
(defrule r => (printout t (sq (random 1 100)) " " (twice (gensym)) crlf))
(reset)
(run)
(clear)
(deftemplate player (slot name) (slot score (default 0)) (slot turns (default 0)))
(deffacts players (player (name ann)) (player (name bob)) (player (name cy)))
(defrule roll
  ?p <- (player (name ?n) (score ?s) (turns ?t&:(< ?t 5)))
  (not (player (turns ?t2&:(< ?t2 ?t))))
  =>
  (bind ?d (random 1 6))
  (modify ?p (score (+ ?s ?d)) (turns (+ ?t 1)))
  (printout t ?n " rolls " ?d crlf))
(defrule bonus
  (player (name ?n) (score ?s&:(> ?s 12)))
  (not (bonus ?n))
  =>
  (assert (bonus ?n))
  (printout t ?n " gets a bonus " (random 1 3) crlf))
(defrule winner
  (declare (salience -10))
  (player (name ?n) (score ?s))
  (not (player (score ?s2&:(> ?s2 ?s))))
  =>
  (printout t "winner " ?n " with " ?s crlf))
(seed 42)
(reset)
(run)
(seed 3)
(set-strategy breadth)
(reset)
(run)
(exit)

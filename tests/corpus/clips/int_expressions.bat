; Integer expressions in rules (tests, joins, actions), where prodc computes ints as i64s
; before its general interpreter: wrapping + - *, div and mod of negative numbers, comparisons
; of ints with floats, nth$ past either end of a list (nil), an if as an argument, and the
; errors of a zero divisor.
(deftemplate n (slot v) (multislot l))
(defrule wrap (n (v ?v&:(> (+ ?v 9223372036854775807) 0)))
   => (printout t "wrap " ?v " " (+ ?v 9223372036854775807) " " (* ?v 4611686018427387904) " " (- (- 0 ?v) 9223372036854775807) crlf))
(defrule divmod (n (v ?v&:(< ?v 0)))
   => (printout t "divmod " (div ?v 3) " " (mod ?v 3) " " (div 7 ?v) " " (mod 7 ?v) " " (div ?v -1) crlf))
(defrule mixed (n (v ?v&:(= ?v 2.0)))
   => (printout t "mixed " (= ?v 2) " " (<> ?v 2.5) " " (< ?v 2.5) " " (>= (+ ?v 0.5) 2.5) crlf))
(defrule nth (n (v ?v) (l $?l&:(neq (nth$ ?v ?l) nil)))
   => (printout t "nth " ?v " " (nth$ ?v ?l) " " (nth$ (+ ?v 10) ?l) " " (nth$ 0 ?l) crlf))
(defrule pairs (n (v ?a)) (n (v ?b&:(= (mod (+ ?a ?b) 5) 0)&:(< ?a ?b)))
   => (printout t "pair " ?a " " ?b " " (if (> ?a 0) then (* ?a ?b) else (- ?a ?b)) crlf))
(defrule zero (declare (salience -10)) (n (v 0))
   => (printout t "zero " (mod 5 (- 3 3)) crlf))
(assert (n (v 2) (l a b c)) (n (v -7) (l x)) (n (v 1) (l p q)) (n (v 3)) (n (v 2.0)) (n (v 0)))
(run)
(exit)

; Join tests of eq / neq / and / or / not over variables, constants, nth$ and if (what the
; engine decides without the interpreter), including an index out of range (nil) and the
; | connective over variables.
(deffunction flip (?l) (if (eq ?l L) then R else (if (eq ?l R) then L else ?l)))
(defrule pick
   (want ?k ?x)
   (list ?id $?l&:(eq (nth$ ?k ?l) ?x))
   =>
   (printout t "pick " ?k " " ?x " in " ?id crlf))
(defrule flipped
   (want ?k ?x)
   (list ?id $?l&:(eq (flip (nth$ ?k ?l)) ?x))
   =>
   (printout t "flipped " ?k " " ?x " in " ?id crlf))
(defrule none-at
   (want ?k ?x)
   (not (list ? $?l&:(or (eq (nth$ ?k ?l) ?x) (and (neq ?k 1) (eq (nth$ 1 ?l) ?x)))))
   =>
   (printout t "none " ?k " " ?x crlf))
(defrule one-of
   (pair ?a ?b)
   (list ?id ?first&?a|?b $?)
   =>
   (printout t "one-of " ?id " " ?first crlf))
(assert (list a L R x) (list b R L) (list c x))
(assert (want 1 L) (want 2 L) (want 3 x) (want 5 nil) (want 2 R) (want 9 q))
(assert (pair x R))
(run)
(exit)

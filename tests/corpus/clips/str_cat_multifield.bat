; str-cat and sym-cat take single values: a multifield argument is an error (the argument's
; place named), which halts the rule; implode$ is the way to join a multifield.
(defrule join-bad (l $?m) => (printout t "x" (str-cat a ?m) "y" crlf) (printout t "after" crlf))
(defrule join-good (declare (salience 5)) (l $?m) => (printout t (str-cat "<" (implode$ ?m) ">") " " (sym-cat (nth$ 1 ?m) -1) crlf))
(defrule sym-bad (s $?m) => (printout t (sym-cat ?m) crlf))
(assert (l b c))
(run)
(assert (s 1))
(run)
(exit)

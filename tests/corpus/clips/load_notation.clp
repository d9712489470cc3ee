; load_notation.clp: what `load` prints for rules without conditions and for MAIN given its
; specifications again
(defrule first-empty => (printout t "first" crlf))
(defrule tested (declare (salience 1)) (test (> 2 1)) => (printout t "tested" crlf))
(defmodule MAIN (export ?ALL))
(defrule second-empty => (printout t "second" crlf))
(defrule pattern (go) => (printout t "pattern" crlf))
(defmodule OTHER (import MAIN ?ALL))
(defrule other-empty => (printout t "other" crlf))

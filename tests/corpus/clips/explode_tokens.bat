; explode$ and string-to-field read text with CLIPS's scanner: numbers, strings and symbols as
; themselves, every other token (variables, wildcards, globals, parentheses, connectives) as a
; string; a ; starts a comment.
(deffunction show (?m) (printout t (length$ ?m) ":") (progn$ (?x ?m) (printout t " [" (type ?x) " " ?x "]")) (printout t crlf))
(show (explode$ "?x $?y ?*g* ? $?"))
(show (explode$ "a(b)c"))
(show (explode$ "x&y|z~w"))
(show (explode$ "a;comment b"))
(show (explode$ "<- => < > = :"))
(show (explode$ "1e5 + - 1. .5 -.5 +3 0x10 1e 007"))
(show (explode$ "abc\"d e\" f"))
(show (explode$ "  "))
(show (explode$ "a\tb\nc"))
(printout t (string-to-field "?x y") " " (type (string-to-field "(a")) " " (string-to-field ";c") crlf)
(exit)

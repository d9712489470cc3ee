; deftemplate facets: type, allowed-values, range, defaults derived from the type and facets
(deftemplate item
   (slot i (type INTEGER))
   (slot f (type FLOAT))
   (slot n (type NUMBER))
   (slot s (type SYMBOL))
   (slot str (type STRING))
   (slot lex (type LEXEME))
   (slot color (type SYMBOL) (allowed-values red green blue))
   (slot size (allowed-values small medium large) (default medium))
   (slot pct (type INTEGER) (range 0 100) (default 50))
   (multislot m (type INTEGER))
   (slot any))
(reset)
(assert (item))
(assert (item (i 7) (f 2.5) (n 3) (s abc) (str "xyz") (lex "q") (color blue) (size large) (pct 100) (m 1 2 3) (any 4.0)))
(facts)
(defrule show
   (item (i ?i) (color ?c) (size ?z) (pct ?p) (m $?m))
   =>
   (printout t ?i " " ?c " " ?z " " ?p " " ?m crlf))
(run)
(exit)

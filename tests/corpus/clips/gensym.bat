; gensym and gensym*: gen1, gen2, ... unique symbols; setgen restarts the counter
(printout t (gensym) " " (gensym) " " (gensym) crlf)
(printout t (gensym*) " " (gensym*) crlf)
(setgen 100)
(printout t (gensym) " " (gensym*) crlf)
(printout t (symbolp (gensym)) crlf)
(assert (gen103))
(printout t "gensym* skips the existing symbol gen103: " (gensym*) crlf)
(setgen 103)
(printout t "gensym does not: " (gensym) crlf)
(defrule name-it
   (thing ?t)
   =>
   (printout t ?t " is named " (gensym*) crlf))
(reset)
(assert (thing a) (thing b))
(run)
(exit)

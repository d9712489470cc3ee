; The names CLIPS 5 gave (field, multifield, member, nth, !=, str-explode, str-implode,
; mv-subseq, mv-delete, mv-replace), which CLIPS 6.30 still takes, and a computed value written
; as a return-value constraint in a fact: (x =(+ 1 2)).
(deftemplate node (field id) (field depth) (multifield path))
(deffacts start (node (id a) (depth =(* 2 3)) (path x)) (pair =(+ 1 1) b))
(defrule deepen
   ?n <- (node (id ?id) (depth ?d&:(< ?d 8)) (path $?p))
   =>
   (duplicate ?n (depth =(+ ?d 1)) (path =(create$ ?p ?d))))
(defrule report
   (node (id ?id) (depth ?d&:(!= ?d 6)) (path $?p))
   =>
   (printout t ?id " " ?d " " (member ?d ?p) " " (nth 1 ?p) " " (length ?p) crlf))
(reset)
(facts)
(run)
(printout t (member c (create$ a b c)) " " (member z (create$ a b)) crlf)
(printout t (!= 1 2) " " (!= 1 1.0) crlf)
(printout t (str-explode "a b 3") " " (str-implode (create$ a "b" 3)) crlf)
(printout t (mv-subseq 2 3 (create$ a b c d)) " " (mv-delete 2 (create$ a b c d)) crlf)
(printout t (mv-replace 2 (create$ a b c d) z) crlf)
(assert (node (id b) (depth =(- 10 3)) (path)))
(assert (pair =(+ 2 2) =(sym-cat q 1)))
(facts)
(exit)

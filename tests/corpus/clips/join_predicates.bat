; join_predicates: `:` predicates and `|` that read earlier patterns' variables, in positive
; patterns and inside `not` / `exists`, with blockers that come and go, watched
(deftemplate cand (slot j) (multislot labels))
(deffunction flip (?l) (if (eq ?l L) then R else (if (eq ?l R) then L else ?l)))
(defrule pair
   (item ?a ?x)
   (item ?b ?y&:(> ?y ?x)&~?x)
   =>
   (printout t "pair " ?a " " ?b crlf))
(defrule either
   (item ?a ?x)
   (tag ?a ?t&red|?x)
   =>
   (printout t "either " ?a " " ?t crlf))
(defrule lonely
   (cand (j ?p) (labels $?ls))
   (link ?p ?k ?q)
   (not (cand (j ?q) (labels $?ql&:(eq (nth$ ?k ?ql) (flip (nth$ ?k ?ls))))))
   =>
   (printout t "lonely " ?p " " ?ls " via " ?q crlf))
(defrule some-bigger
   (item ?a ?x)
   (exists (item ?b ?y&:(> ?y (* 2 ?x))))
   =>
   (printout t "some bigger than twice " ?a crlf))
(defrule retract-cand
   ?c <- (kill ?p ?first)
   ?d <- (cand (j ?p) (labels ?first $?))
   =>
   (retract ?c ?d))
(watch activations)
(reset)
(assert (item a 1) (item b 3) (item c 3) (item d 7))
(assert (tag a red) (tag b 3) (tag c blue))
(assert (cand (j 1) (labels L R)) (cand (j 2) (labels R L)) (cand (j 2) (labels + +)))
(assert (link 1 1 2) (link 2 2 1))
(run)
(assert (kill 2 R))
(run)
(assert (kill 2 +) (cand (j 2) (labels L L)))
(run)
(assert (item e 20))
(run)
(exit)

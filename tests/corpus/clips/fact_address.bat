; fact-address binding ?f <- pattern; retract / modify / duplicate by address; fact-index
(deftemplate acct (slot id) (slot bal))
(deffacts d (acct (id 1) (bal 100)) (acct (id 2) (bal 5)) (tmp a) (tmp b))
(defrule drop-tmp
   ?f <- (tmp ?x)
   =>
   (printout t "retracting f-" (fact-index ?f) " (tmp " ?x ")" crlf)
   (retract ?f))
(defrule fee
   (declare (salience -1))
   ?a <- (acct (id ?i) (bal ?b&:(< ?b 10)))
   =>
   (printout t "acct " ?i " low, topped up by 10 minus fee to f-" (fact-index ?a) crlf)
   (bind ?new (modify ?a (bal (- (+ ?b 10) 1))))
   (printout t "modified fact is now f-" (fact-index ?new) crlf))
(defrule rich
   (declare (salience -2))
   ?a <- (acct (id ?i&:(< ?i 100)) (bal ?b&:(> ?b 50)))
   (not (acct (id =(+ ?i 100))))
   =>
   (duplicate ?a (id (+ ?i 100))))
(reset)
(run)
(facts)
(exit)

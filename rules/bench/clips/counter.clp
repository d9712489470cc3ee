;; Modify-loop benchmark: one counter fact modified LIMIT times by one rule (each modify is a
;; retract + assert, so the fact index grows by one each time); a second rule watches for multiples
;; of 100000 and a third reports at the end.
(deftemplate counter (slot n) (slot sum))
(defglobal ?*limit* = 500000 ?*marks* = 0)

(defrule count
   ?c <- (counter (n ?n&:(< ?n ?*limit*)) (sum ?s))
   =>
   (modify ?c (n (+ ?n 1)) (sum (mod (+ ?s ?n) 1000003))))

(defrule mark
   (declare (salience 10))
   (counter (n ?n&:(= (mod ?n 100000) 0)))
   =>
   (bind ?*marks* (+ ?*marks* 1))
   (printout t "at " ?n crlf))

(defrule done
   (counter (n ?n&:(>= ?n ?*limit*)) (sum ?s))
   =>
   (printout t "counter reached " ?n ", checksum " ?s ", marks " ?*marks* crlf))

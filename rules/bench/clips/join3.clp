;; Join-heavy benchmark: count the directed triangles x -> y -> z -> x of a generated graph with a
;; 3-way join over ~30k edge facts. Graph: node x in 0..N-1 has an edge to (k*x + k*k + 1) mod N
;; for k = 1..DEGREE (duplicate edges are refused by CLIPS, self-loops are ignored by the rule).
(defglobal ?*triangles* = 0 ?*n* = 3000 ?*degree* = 16)

(deffunction add-edges (?x ?n)
   (loop-for-count (?k 1 ?*degree*)
      (assert (e ?x (mod (+ (* ?k ?x) (* ?k ?k) 1) ?n)))))

(defrule generate
   ?g <- (generate ?x&:(< ?x ?*n*))
   =>
   (retract ?g)
   (add-edges ?x ?*n*)
   (assert (generate (+ ?x 1))))

(defrule triangle
   (e ?x ?y&~?x)
   (e ?y ?z&~?x&~?y)
   (e ?z ?x)
   (test (and (< ?x ?y) (< ?x ?z)))
   =>
   (bind ?*triangles* (+ ?*triangles* 1)))

(defrule report
   (declare (salience -10))
   (generate ?x&:(>= ?x ?*n*))
   =>
   (printout t "nodes " ?*n* ", triangles " ?*triangles* crlf))

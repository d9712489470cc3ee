; a zebra-style puzzle: many joins with ~ and & constraints, a deffunction asserting the candidates
(deftemplate avh (slot a) (slot v) (slot h (type INTEGER)))
(defrule find-solution
  (avh (a smoker) (v englishman) (h ?n1))
  (avh (a color) (v red) (h ?c1&?n1))
  (avh (a smoker) (v spaniard) (h ?n2&~?n1))
  (avh (a pet) (v dog) (h ?p1&?n2))
  (avh (a smoker) (v japanese) (h ?n3&~?n2&~?n1))
  (avh (a smoker) (v norwegian) (h ?n4&1&~?n3&~?n2&~?n1))
  (avh (a smoker) (v ukrainian) (h ?n5&~?n4&~?n3&~?n2&~?n1))
  (avh (a color) (v blue) (h ?c2&:(or (= ?c2 (- ?n4 1)) (= ?c2 (+ ?n4 1)))&~?c1))
  =>
  (printout t "englishman " ?n1 " spaniard " ?n2 " japanese " ?n3 " norwegian " ?n4 " ukrainian " ?n5 " blue " ?c2 crlf))
(deffunction gen (?a $?vals)
  (loop-for-count (?h 1 5) do
    (foreach ?v ?vals (assert (avh (a ?a) (v ?v) (h ?h))))))
(reset)
(gen smoker englishman spaniard japanese norwegian ukrainian)
(gen color red blue)
(gen pet dog)
(watch statistics)
(run)
(exit)

within TeaPlucking;
package Components "The hand, the grip, the petiole and the branch"
end Components;

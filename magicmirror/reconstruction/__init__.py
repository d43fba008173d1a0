"""Static modeling: photos' landmarks -> personalized neutral mesh b0 and its blendshapes (paper 4.1)."""

<Action name="Goto place" place="*" sigma="0.0225, 0.0225, 0.01" lambda="0.2" time="0, 0" description="Experiments 1 and 3 (§7.2.1): a manually added Random goto: entering the pool it settles on one of the world's named free places, at random, as its location; reserving the base is driving there, and there is no aPlan" version="1">
</Action>

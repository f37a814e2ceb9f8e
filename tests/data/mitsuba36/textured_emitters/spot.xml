<scene version="3.0.0">
    <default name="spp" value="64"/>
    <!-- A spot light projecting an sRGB bitmap onto a diffuse floor. -->
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world"><lookat origin="0, -3.0, 2.4" target="0, 0, 0" up="0, 0, 1"/></transform>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/>
            <rfilter type="box"/></film>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale value="2"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.6, 0.6"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="2"/><rotate x="1" angle="90"/><translate y="2" z="1"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5, 0.5, 0.5"/></bsdf>
    </shape>
    <emitter type="spot">
        <transform name="to_world"><lookat origin="0.2, -0.3, 2" target="0, 0.2, 0" up="0, 1, 0"/></transform>
        <rgb name="intensity" value="6, 6, 6"/>
        <float name="cutoff_angle" value="35"/>
        <texture type="bitmap" name="texture"><string name="filename" value="pattern.png"/></texture>
    </emitter>
</scene>
